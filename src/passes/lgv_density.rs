//! The light gathering volume read as a density estimate (docs/GI.md "The density LGV"): the irradiance of
//! photon arrivals gathered in a 3D grid and divided by the surface area each cell holds, looked up at the
//! receiver. The poster's reading of its own LGV ("gathers the irradiance of photons"; each photon stands for
//! its share A / N of the surface): no transport across the grid, so no propagation error, no self-lighting
//! (a surface's own reflected light never reaches it: only arrivals after a scattering event are gathered, and
//! they are the light other surfaces sent) and an error that falls with the photon count.
//!
//! - **inject** (glsl/lgv_density_inject.comp): every arrival after at least one scattering event (caustic ones
//!   go to the SSLGV when it runs) adds its flux to the cell that holds the hit, in 64-bit fixed point, split by
//!   its surface's orientation ([`Orientation`]).
//! - **area** (CPU, once per scene: [`cell_areas`]): the surface area each cell holds, split the same way.
//! - **resolve** (glsl/lgv_density_resolve.comp): flux and area as floats, per cell and orientation bin.
//! - **direction**: each bin also sums its arrivals' luminance-weighted incident directions; a rough
//!   specular lobe reflects the light by the mean direction it came from (lgv_lookup.glsl `lgv_lobe_reflection`).
//! - **lookup** (glsl/common/lgv_lookup.glsl): E(y, n) = sum_c t_c(y) F_c(n) / sum_c t_c(y) A_c(n) over the 8
//!   cells around the receiver y with trilinear weights t_c(y), a ratio of two kernel sums (the kernel: a cell
//!   box convolved with a tent of one cell): exact for any uniformly lit surface whatever the cells hold, and
//!   cells without surface drop out. Scattering each arrival to its 8 cells instead (a tent on both sides)
//!   measured as accurate with 4/3 the cell size and costs 8x the atomics (docs/GI.md).
//!
//! Orientations ([`Orientation::Normal`], the default `--gather lgv`): six bins along +-x, +-y, +-z, a surface of
//! normal n belonging to bin (axis, sign of n_axis) with weight n_axis^2 (a partition of unity, as the ambient
//! cube's). Opposite normals never share a bin, so the two sides of a wall in one cell do not share light, nor
//! do a floor and the wall beside it. [`Orientation::IncidentSh`] (`--gather lgv-sh`) is the poster's literal
//! reading: the L1 SH of the photons' incident directions over the cell's whole area.

use super::photons::PhotonTracer;
use super::raycast::dispatch_rows;
use crate::passes::lgv::{fixed_point_scale, LgvGrid, LgvLookup, LgvMode};
use crate::scene::bvh::Bvh;
use crate::scene::Scene;
use crate::vk::{
    buffer_barrier, vk, Access, Buffer, ComputePipeline, Context, DescriptorWrites, GpuTimer,
    MemoryLocation,
};
use anyhow::Result;
use glam::{IVec3, Vec3};
use std::sync::Arc;

/// How arrivals in a cell are told apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    /// Six bins by the normal of the surface the photon landed on.
    Normal,
    /// The L1 SH of the incident directions, one area per cell.
    IncidentSh,
}

impl Orientation {
    fn mode(self) -> LgvMode {
        match self {
            Orientation::Normal => LgvMode::DensityNormal,
            Orientation::IncidentSh => LgvMode::DensitySh,
        }
    }
}

/// Orientation bins per cell.
pub const BINS_PER_CELL: u64 = 6;
/// Vec4 slots per cell in the resolved grid (lgv_lookup.glsl): six orientation bins of (flux RGB, area), then the
/// six bins' luminance-weighted incident direction sums (xyz, 0), whose ratio to the bin's flux luminance is the
/// mean direction its light arrived from (a rough lobe reflects it by its moments: lgv_lookup.glsl
/// `lgv_lobe_reflection`); or the SH of R, G, B and (area, 0, 0, 0).
pub const SLOTS_PER_CELL: u64 = 2 * BINS_PER_CELL;
/// Fixed-point sums per cell: 6 bins x 3 channels, then 6 bins x 3 direction sums (the SH reading uses the
/// first 12).
const SUMS_PER_CELL: u64 = BINS_PER_CELL * (3 + 3);

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct InjectPush {
    grid: LgvGrid,
    slots: u32,
    scale: f32,
    mode: u32,
    /// Leave caustic arrivals (L S+ D) out: the SSLGV has them.
    skip_caustics: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ResolvePush {
    cells: u32,
    mode: u32,
    inv_scale: f32,
    _pad: u32,
}

/// The cell that holds `p` (as lgv_density_inject.comp finds it), if inside the grid (its margin keeps every
/// surface inside).
pub fn holding_cell(grid: &LgvGrid, p: Vec3) -> Option<usize> {
    let dims = grid.dims().as_ivec3();
    let cell = ((p - grid.origin()) / grid.cell_size()).floor().as_ivec3();
    (cell.cmpge(IVec3::ZERO).all() && cell.cmplt(dims).all())
        .then(|| ((cell.z * dims.y + cell.y) * dims.x + cell.x) as usize)
}

/// Pieces of triangles that straddle cells are split down to this share of a cell face, then go whole to the
/// cell of their centroid (a cell's area is then off by at most about its perimeter times such a piece's size).
const FINEST_PIECE: f32 = 1.0 / 4096.0;

/// Which sides of each triangle (front: the side its winding's normal points to, back) count as receiving
/// area: not a side that faces the inside of a closed body thinner than [`THIN_BODY_CELLS`] cells, whose
/// area would share cells and bins with the body's lit outer faces (unless the body transmits: photons refract
/// into glass and land on its inner sides). Rays along the side's normal from four
/// points of the triangle that all hit other triangles from behind (their shading normals along the ray) within
/// that distance are inside such a body: a wall with thickness seen from the wall's inside, a small block from
/// within. Without the test a thick wall's cells would hold twice the area its photons land on (measured: the
/// glass-and-mirror box's indirect light at 0.54x the splats'); a room modelled as a closed box seen from
/// inside is farther across than that, and keeps its inner sides.
fn receiving_sides(scene: &Scene, grid: &LgvGrid) -> Vec<[bool; 2]> {
    let triangles = scene.triangles();
    let bvh = Bvh::build(&scene.vertices, &triangles);
    let corners = |t: &[u32; 3]| t.map(|i| Vec3::from(scene.vertices[i as usize].position));
    // Which way a surface faces is its authored (shading) normal's: files wind closed rooms either way.
    let shading = |t: &[u32; 3]| {
        t.iter()
            .map(|&i| Vec3::from(scene.vertices[i as usize].normal))
            .sum::<Vec3>()
    };
    let offset = 1e-4 * scene.bounds.radius().max(1e-3);
    let far = THIN_BODY_CELLS * grid.cell_size();
    in_parallel(&triangles, |t| {
        // Photons refract into a transmitting body and land on its inner sides: those receive as any.
        if scene.materials[scene.vertices[t[0] as usize].material as usize].transmission > 0.0 {
            return [true, true];
        }
        let [a, b, c] = corners(t);
        let (centroid, n) = ((a + b + c) / 3.0, (b - a).cross(c - a).normalize_or_zero());
        // From the centroid and halfway to each corner: a side is inside a body only if every ray says so
        // (a floor under a block it carries is not).
        let points = [
            centroid,
            0.5 * (centroid + a),
            0.5 * (centroid + b),
            0.5 * (centroid + c),
        ];
        [n, -n].map(|side| {
            points.iter().any(|&p| {
                bvh.intersect(p + offset * side, side, far)
                    .is_none_or(|hit| shading(&triangles[hit.triangle as usize]).dot(side) <= 0.0)
            })
        })
    })
    .into_iter()
    .flatten()
    .collect()
}

/// `f` of every item, split into as many contiguous runs as the machine has cores (at most 16), each run on a
/// thread of its own; the runs' results in order, so the caller sees the items' order whatever the core count.
fn in_parallel<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<Vec<R>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(16));
    let run = items.len().div_ceil(threads).max(1);
    std::thread::scope(|scope| {
        let f = &f;
        let handles: Vec<_> = items
            .chunks(run)
            .map(|chunk| scope.spawn(move || chunk.iter().map(f).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a cell-area worker does not panic"))
            .collect()
    })
}

/// Triangles whose pieces [`cell_areas`] finds at a time, on every core: bounds the pieces held before they are
/// added up.
const TRIANGLES_PER_ROUND: usize = 1 << 14;

/// Bodies thinner than this many cells have their inner sides left out of the receiving area
/// ([`receiving_sides`]): a receiver's lookup reaches a cell beyond its own.
const THIN_BODY_CELLS: f32 = 2.0;

/// Per cell, the surface area it holds (m2), in its [`BINS_PER_CELL`] bins: for [`Orientation::Normal`] per
/// orientation bin (+x, -x, +y, -y, +z, -z: a side of unit normal n puts n_axis^2 of its area in the bin of
/// n_axis' sign), counting the sides that can receive light ([`receiving_sides`]); for
/// [`Orientation::IncidentSh`] the triangles' area in the first slot. Triangles are halved at their longest edge
/// until a piece lies in one cell (all its corners do: the cell is convex), each piece counted with the normal
/// interpolated at its centroid (the shading normal photons record).
pub fn cell_areas(scene: &Scene, grid: &LgvGrid, orientation: Orientation) -> Vec<[f32; 6]> {
    let mut areas = vec![[0f32; 6]; grid.cell_count() as usize];
    let finest = FINEST_PIECE * grid.cell_size() * grid.cell_size();
    let sides = match orientation {
        Orientation::Normal => receiving_sides(scene, grid),
        Orientation::IncidentSh => Vec::new(),
    };
    // Each triangle's shares (cell, slot, area) are found in parallel, summed per cell and slot within the
    // triangle in the order its pieces come, and added up in triangle order: the sums are those of one thread,
    // bit for bit. Summed within the triangle, not kept piece by piece: a wall across R x R cells is split into
    // some 64 R^2 pieces, and a round's pieces took 1.9 GB for a Cornell box at 64 cells (review).
    let shares_of = |&k: &usize| {
        let mut shares: Vec<(usize, usize, f32)> = Vec::new();
        let mut share_of: std::collections::HashMap<(usize, usize), usize> = Default::default();
        let mut add = |cell: usize, slot: usize, area: f32| {
            let i = *share_of.entry((cell, slot)).or_insert_with(|| {
                shares.push((cell, slot, 0.0));
                shares.len() - 1
            });
            shares[i].2 += area;
        };
        let t = &scene.indices[3 * k..3 * k + 3];
        let v = [0, 1, 2].map(|k| scene.vertices[t[k] as usize]);
        let p = v.map(|v| Vec3::from(v.position));
        // The winding's normal: which side is the front (files may author shading normals against it).
        let geometric = (p[1] - p[0]).cross(p[2] - p[0]);
        let mut pieces = vec![(p, v.map(|v| Vec3::from(v.normal)))];
        while let Some((p, n)) = pieces.pop() {
            let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
            if area.is_nan() || area <= 0.0 {
                continue;
            }
            let cells = p.map(|p| holding_cell(grid, p));
            if area > finest && (cells[0] != cells[1] || cells[1] != cells[2]) {
                // Halve at the longest edge (from corner i to i + 1).
                let i = (0..3)
                    .max_by(|&a, &b| {
                        let len = |k: usize| (p[(k + 1) % 3] - p[k]).length_squared();
                        len(a).total_cmp(&len(b))
                    })
                    .unwrap_or(0);
                let j = (i + 1) % 3;
                let mid = (0.5 * (p[i] + p[j]), (n[i] + n[j]).normalize_or_zero());
                let (mut first, mut second) = ((p, n), (p, n));
                (first.0[j], first.1[j]) = mid;
                (second.0[i], second.1[i]) = mid;
                pieces.extend([first, second]);
                continue;
            }
            let Some(cell) = holding_cell(grid, (p[0] + p[1] + p[2]) / 3.0) else {
                continue;
            };
            let normal = (n[0] + n[1] + n[2]).normalize_or_zero();
            match orientation {
                Orientation::Normal => {
                    for (side, sign) in sides[k].iter().zip([1.0f32, -1.0]) {
                        if !side {
                            continue;
                        }
                        // The shading normal on this side, as the photons arriving there record it.
                        let facing = match normal.dot(sign * geometric) < 0.0 {
                            true => -normal,
                            false => normal,
                        };
                        for axis in 0..3 {
                            let bin = 2 * axis + (facing[axis] < 0.0) as usize;
                            add(cell, bin, area * facing[axis] * facing[axis]);
                        }
                    }
                }
                Orientation::IncidentSh => add(cell, 0, area),
            }
        }
        shares
    };
    let triangles: Vec<usize> = (0..scene.indices.len() / 3).collect();
    for round in triangles.chunks(TRIANGLES_PER_ROUND) {
        for (cell, slot, area) in in_parallel(round, shares_of)
            .into_iter()
            .flatten()
            .flatten()
        {
            areas[cell][slot] += area;
        }
    }
    areas
}

pub struct DensityLgv {
    ctx: Arc<Context>,
    pub grid: LgvGrid,
    orientation: Orientation,
    inject: ComputePipeline,
    resolve: ComputePipeline,
    flux_fixed: Buffer,
    area: Buffer,
    /// The result: per cell [`SLOTS_PER_CELL`] vec4 (lgv_lookup.glsl).
    pub cells: Buffer,
    scale: f32,
    skip_caustics: bool,
}

impl DensityLgv {
    /// A density LGV of `grid` over `scene`. `flux_bound` bounds the flux of all photon records together (W, any
    /// channel: [`crate::passes::lgv::flux_bound`]); `skip_caustics` when the SSLGV gathers the caustic arrivals.
    pub fn new(
        ctx: &Arc<Context>,
        scene: &Scene,
        grid: LgvGrid,
        orientation: Orientation,
        flux_bound: f64,
        skip_caustics: bool,
    ) -> Result<Self> {
        let cells = grid.cell_count() as u64;
        grid.ensure_fits(ctx, "a density LGV", cells * SUMS_PER_CELL * 8)?;
        // An arrival's weights sum to 1 over cells and bins; the SH reading's coefficients are below twice its
        // flux (Y1 over the lobe's normaliser, at least 1/4: lgv_density_inject.comp).
        let scale = fixed_point_scale(2.0 * flux_bound);
        let areas = cell_areas(scene, &grid, orientation);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let pipeline = |shader: &str, bindings: u32, push: usize| {
            let bindings: Vec<_> = (0..bindings)
                .map(crate::vk::Binding::storage_buffer)
                .collect();
            ComputePipeline::new(ctx, shader, &bindings, push as u32, &[])
        };
        Ok(Self {
            inject: pipeline(
                "lgv_density_inject.comp",
                2,
                std::mem::size_of::<InjectPush>(),
            )?,
            resolve: pipeline(
                "lgv_density_resolve.comp",
                3,
                std::mem::size_of::<ResolvePush>(),
            )?,
            flux_fixed: Buffer::new(
                ctx,
                "lgv density flux (fixed point)",
                cells * SUMS_PER_CELL * 8,
                storage | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )?,
            area: Buffer::with_data(
                ctx,
                "lgv density area",
                bytemuck::cast_slice(&areas),
                storage,
            )?,
            cells: Buffer::new(
                ctx,
                "lgv density cells",
                cells * SLOTS_PER_CELL * 16,
                storage | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuOnly,
            )?,
            grid,
            orientation,
            scale,
            skip_caustics,
            ctx: ctx.clone(),
        })
    }

    /// How it reads cells: its grid and orientation bins ([`cell_areas`] of a moved scene).
    pub fn layout(&self) -> (LgvGrid, Orientation) {
        (self.grid, self.orientation)
    }

    /// The surface area each cell holds after the scene has moved: [`cell_areas`] with [`DensityLgv::layout`].
    pub fn update(&self, areas: &[[f32; 6]]) -> Result<()> {
        let bytes = bytemuck::cast_slice(areas);
        Buffer::overwrite(&self.ctx, "lgv density area", &[(&self.area, bytes)])
    }

    /// Bytes of a density LGV on `grid`: the fixed-point sums, the areas and the resolved cells.
    pub fn bytes(grid: &LgvGrid) -> u64 {
        grid.cell_count() as u64 * (SUMS_PER_CELL * 8 + BINS_PER_CELL * 4 + SLOTS_PER_CELL * 16)
    }

    /// Adds the arrivals of batch `batch` of `photons` (ComputeRead-ready); the first batch starts from an empty
    /// grid. Call [`DensityLgv::resolve`] after the last.
    pub fn inject(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        photons: &PhotonTracer,
        batch: u32,
    ) {
        timer.begin(cmd, "lgv inject");
        self.flux_fixed.record_batch_sum(cmd, batch);
        let push = InjectPush {
            grid: self.grid,
            slots: photons.slots(batch),
            scale: self.scale,
            mode: self.orientation.mode() as u32,
            skip_caustics: self.skip_caustics as u32,
        };
        let writes = DescriptorWrites::new()
            .storage_buffer(0, photons.records())
            .storage_buffer(1, &self.flux_fixed);
        dispatch_rows(
            &self.ctx,
            &self.inject,
            cmd,
            &writes,
            bytemuck::bytes_of(&push),
            push.slots,
        );
        timer.end(cmd);
    }

    /// Turns the injected sums into [`DensityLgv::cells`], left ComputeWrite.
    pub fn resolve(&self, cmd: vk::CommandBuffer, timer: &mut GpuTimer) {
        timer.begin(cmd, "lgv resolve");
        buffer_barrier(
            &self.ctx,
            cmd,
            &self.flux_fixed,
            Access::ComputeReadWrite,
            Access::ComputeRead,
        );
        let push = ResolvePush {
            cells: self.grid.cell_count(),
            mode: self.orientation.mode() as u32,
            inv_scale: 1.0 / self.scale,
            _pad: 0,
        };
        let writes = DescriptorWrites::new()
            .storage_buffer(0, &self.flux_fixed)
            .storage_buffer(1, &self.area)
            .storage_buffer(2, &self.cells);
        self.resolve.dispatch(
            cmd,
            &writes,
            bytemuck::bytes_of(&push),
            [push.cells, 1, 1],
            [64, 1, 1],
        );
        timer.end(cmd);
    }

    /// What the composite and specular passes read.
    pub fn lookup(&self) -> LgvLookup<'_> {
        LgvLookup {
            grid: self.grid,
            cells: &self.cells,
            mode: self.orientation.mode(),
        }
    }

    /// The resolved cells after the last submitted frame: per cell [`SLOTS_PER_CELL`] vec4.
    pub fn read_cells(&self) -> Result<Vec<[f32; 4]>> {
        let bytes = self.cells.read_back(Access::ComputeRead)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::test_scenes::scene_of;
    use crate::scene::Bounds;

    #[test]
    fn the_holding_cell_is_the_one_whose_box_contains_the_point() {
        let bounds = Bounds {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        };
        // 8 cells of 0.125 and one of margin: cell (1, 1, 1) spans [0, 0.125)^3.
        let grid = LgvGrid::over(&bounds, 8).unwrap();
        let d = grid.dims().x as usize;
        let index = |x: usize, y: usize, z: usize| (z * d + y) * d + x;
        assert_eq!(holding_cell(&grid, Vec3::splat(0.01)), Some(index(1, 1, 1)));
        assert_eq!(
            holding_cell(&grid, Vec3::new(0.13, 0.0, 0.99)),
            Some(index(2, 1, 8))
        );
        assert_eq!(holding_cell(&grid, Vec3::splat(-5.0)), None);
    }

    /// The bins' areas summed over the grid.
    fn total(scene: &Scene, grid: &LgvGrid, o: Orientation) -> [f64; 6] {
        cell_areas(scene, grid, o).iter().fold([0f64; 6], |s, a| {
            [0, 1, 2, 3, 4, 5].map(|k| s[k] + a[k] as f64)
        })
    }

    #[test]
    fn open_surfaces_hold_their_area_on_both_sides_split_by_orientation() {
        // A floor (normal +y), a wall (+x) and a tilted quad (normal (0, -0.6, -0.8)), 1 m2 each and apart, so
        // that nothing closes around either side of any of them.
        let scene = scene_of(&[
            (Vec3::ZERO, Vec3::Z, Vec3::X),
            (Vec3::new(3.0, 0.0, 0.0), Vec3::Y, Vec3::Z),
            (Vec3::new(5.0, 0.2, 0.5), Vec3::X, Vec3::new(0.0, -0.8, 0.6)),
        ]);
        let grid = LgvGrid::over(&scene.bounds, 7).unwrap();
        let by_bin = total(&scene, &grid, Orientation::Normal);
        let expected = [1.0, 1.0, 1.36, 1.36, 0.64, 0.64];
        for k in 0..6 {
            assert!((by_bin[k] - expected[k]).abs() < 1e-4, "{by_bin:?}");
        }
        let sh = total(&scene, &grid, Orientation::IncidentSh);
        assert!(
            (sh[0] - 3.0).abs() < 1e-4 && sh[1..].iter().all(|&a| a == 0.0),
            "{sh:?}"
        );
    }

    #[test]
    fn a_thin_closed_body_holds_area_only_on_its_outer_sides_unless_it_transmits() {
        // The unit cube as six outward-facing quads: the inner sides face the inside of a closed body.
        let (o, x, y, z) = (Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z);
        let scene = scene_of(&[
            (o, x, z),
            (y, z, x),
            (o, z, y),
            (x, y, z),
            (o, y, x),
            (z, x, y),
        ]);
        // One cell across it is a thin body: each face's outer side only, one face per bin. Eight cells across it
        // is a room seen from inside: both sides count. A glass body's inner sides receive the photons that
        // refract into it, at any size.
        let mut glass = scene.clone();
        glass.materials[0].transmission = 1.0;
        for (scene, cells, faces_per_bin) in [(&scene, 1, 1.0), (&scene, 8, 2.0), (&glass, 1, 2.0)]
        {
            let grid = LgvGrid::over(&scene.bounds, cells).unwrap();
            let by_bin = total(scene, &grid, Orientation::Normal);
            for (k, area) in by_bin.iter().enumerate() {
                assert!(
                    (area - faces_per_bin).abs() < 1e-4,
                    "{cells} cells, bin {k}: {by_bin:?}"
                );
            }
        }
    }

    #[test]
    fn a_cell_holds_the_surface_inside_it() {
        // A 4 m floor at y = 0.1 over a grid of 0.5 m cells: the cells it crosses hold one cell face each, the
        // others none.
        let scene = scene_of(&[(Vec3::new(-2.0, 0.1, -2.0), Vec3::Z * 4.0, Vec3::X * 4.0)]);
        let grid = LgvGrid::over(
            &Bounds {
                min: Vec3::splat(-2.0),
                max: Vec3::splat(2.0),
            },
            8,
        )
        .unwrap();
        let s = grid.cell_size();
        let areas = cell_areas(&scene, &grid, Orientation::Normal);
        let d = grid.dims();
        for z in 1..d.z - 1 {
            for x in 1..d.x - 1 {
                for y in 0..d.y {
                    let a = areas[((z * d.y + y) * d.x + x) as usize];
                    let expected = if y == 5 { s * s } else { 0.0 };
                    // Both sides of the floor: the +y and -y bins.
                    for bin in [2, 3] {
                        assert!(
                            (a[bin] - expected).abs() < 1e-4 * s * s,
                            "{x} {y} {z}: {a:?}"
                        );
                    }
                    assert_eq!([a[0], a[1], a[4], a[5]], [0.0; 4]);
                }
            }
        }
    }
}
