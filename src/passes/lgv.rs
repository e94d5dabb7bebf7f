//! The propagated light gathering volume (`--gather lpv`, Kaplanyan's light propagation volume; docs/GI.md): a
//! 3D grid over the scene of L1 SH per colour channel. Also the grid ([`LgvGrid`]) and the lookup description
//! ([`LgvLookup`]) the density LGV (src/passes/lgv_density.rs, the default) shares.
//!
//! - **inject** (glsl/lgv_inject.comp): every photon hit on a surface with diffuse albedo rho is a virtual point
//!   light of intensity rho Phi / pi max(0, <n, w>) W/sr, projected to SH (rho Phi / pi) C(n) and added to the
//!   cell of the hit moved half a cell along n, in 64-bit fixed point.
//! - **geometry** (glsl/lgv_geometry.comp): the occlusion volume, from impostor texels (one surfel per texel).
//! - **propagate** (glsl/lgv_propagate.comp): K steps of Kaplanyan's 6-neighbour scheme, ping-pong, summed into
//!   the accumulated grid (which starts as the injected one); occlusion from the second step on.
//!
//! Normalisation: a cell's SH is the intensity (W/sr) of the light leaving it; over the cell's cross-section s^2
//! that is radiance L = I / s^2, so a receiver with normal n gets irradiance E = max(0, <L, C(-n)>) (the light
//! travelling against n) and outgoing radiance albedo / pi E. The integral of a cell's SH is the flux it
//! holds, which is what tests/lgv.rs checks against the photons' diffusely reflected flux.

use super::impostors::Impostors;
use super::photons::PhotonTracer;
use super::raycast::dispatch_rows;
use crate::scene::gpu::SceneGpu;
use crate::scene::Bounds;
use crate::vk::{
    buffer_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context, DescriptorWrites,
    GpuTimer, MemoryLocation,
};
use anyhow::{ensure, Result};
use glam::{UVec3, Vec3, Vec4};
use std::sync::Arc;

/// What the LGV is made of.
#[derive(Clone, Copy, Debug)]
pub struct LgvSettings {
    /// Cells along the scene's longest side (a cell of margin is added on every side); `None`: the scene
    /// analysis chooses ([`crate::scene::analysis::lgv_grid`]).
    pub resolution: Option<u32>,
    /// Propagation steps; `None`: as many as cells along the longest side, so light crosses the scene.
    pub iterations: Option<u32>,
    /// Occlusion by the geometry volume.
    pub occlusion: bool,
}

impl LgvSettings {
    /// Propagation steps on `grid`: [`LgvSettings::iterations`], else the cells along its longest side.
    pub fn steps(&self, grid: &LgvGrid) -> u32 {
        self.iterations.unwrap_or_else(|| grid.dims().max_element())
    }
}

impl Default for LgvSettings {
    fn default() -> Self {
        Self {
            resolution: None,
            iterations: None,
            occlusion: true,
        }
    }
}

/// `LgvGrid` of glsl/common/lgv.glsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LgvGrid {
    /// xyz: minimum corner of cell (0, 0, 0); w: cell size.
    origin_cell: [f32; 4],
    /// xyz: cells per axis; w: cell count.
    dims: [u32; 4],
}

/// Most cells per axis: 256^3 cells of 3 vec4 are 805 MB, beyond any storage buffer binding.
const MAX_RESOLUTION: u32 = 256;

impl LgvGrid {
    /// Cubic cells, `resolution` of them along the longest side of `bounds`, with one cell of margin all round
    /// (the half-cell shift of injection and lookups stays inside).
    pub fn over(bounds: &Bounds, resolution: u32) -> Result<Self> {
        ensure!(
            (1..=MAX_RESOLUTION).contains(&resolution),
            "LGV resolution {resolution} is outside 1..={MAX_RESOLUTION}"
        );
        let extent = (bounds.max - bounds.min).max(Vec3::ZERO);
        let cell = (extent.max_element() / resolution as f32).max(1e-4);
        let dims = (extent / cell).ceil().as_uvec3().max(UVec3::ONE) + 2;
        let origin = bounds.center() - 0.5 * cell * dims.as_vec3();
        Ok(Self {
            origin_cell: origin.extend(cell).into(),
            dims: dims.extend(dims.x * dims.y * dims.z).into(),
        })
    }

    /// Bytes of an LGV's buffers on this grid ([`Lgv::new`]): per cell the fixed-point injection and the sum
    /// (12 coefficients x 8 and x 4) and two propagation steps (the coefficients and 4 send normalisers x 4 each);
    /// per corner the geometry volume in fixed point and in float (4 x 8 + 4 x 4).
    pub fn bytes(&self) -> u64 {
        let (cells, corners) = (self.cell_count() as u64, self.corner_count() as u64);
        cells * (CELL_FLOATS * (8 + 4) + 2 * (CELL_FLOATS + 4) * 4) + corners * 4 * (8 + 4)
    }

    /// Fails unless one storage buffer of `bytes` for `what` on this grid fits the device's binding range, and one
    /// dispatch of 64-cell workgroups (or of corners, one more a side) reaches every cell.
    pub fn ensure_fits(&self, ctx: &Context, what: &str, bytes: u64) -> Result<()> {
        let what = format!("{what} of {:?} cells", self.dims());
        ctx.ensure_bindable(&what, bytes)?;
        let groups = u64::from(self.corner_count().max(self.cell_count())).div_ceil(64);
        let most = u64::from(ctx.limits.max_compute_work_group_count[0]);
        ensure!(
            groups <= most,
            "{what} needs {groups} workgroups in one dispatch; '{}' dispatches at most {most}",
            ctx.info.name
        );
        Ok(())
    }

    pub fn cell_size(&self) -> f32 {
        self.origin_cell[3]
    }

    pub fn dims(&self) -> UVec3 {
        UVec3::from_slice(&self.dims[..3])
    }

    pub fn cell_count(&self) -> u32 {
        self.dims[3]
    }

    /// Corners of the geometry volume: (dims + 1) per axis.
    fn corner_count(&self) -> u32 {
        let c = self.dims() + 1;
        c.x * c.y * c.z
    }

    /// The minimum corner of cell (0, 0, 0).
    pub fn origin(&self) -> Vec3 {
        Vec3::from_slice(&self.origin_cell[..3])
    }
}

/// How a grid's cells are read (LGV_* of glsl/common/lgv_lookup.glsl).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum LgvMode {
    /// Kaplanyan's light propagation volume: per cell the SH of the intensity leaving it ([`Lgv`]).
    Propagated = 1,
    /// Density estimate, six orientation bins of (flux, area) per cell ([`super::lgv_density`]).
    DensityNormal = 2,
    /// Density estimate, the SH of incident directions and the cell's area.
    DensitySh = 3,
}

/// A grid the composite and specular passes look indirect light up in.
#[derive(Clone, Copy)]
pub struct LgvLookup<'a> {
    pub grid: LgvGrid,
    /// ComputeRead-ready.
    pub cells: &'a Buffer,
    pub mode: LgvMode,
}

/// A bound on the diffusely reflected flux of all photon records together (W, any channel), for
/// [`Lgv::new`], when the lights emit `power` W (the largest channel of `ScenePower::total`): a record never
/// carries more flux than its photon left its light with, and a photon has at most `max_bounces` records.
pub fn flux_bound(power: f32, max_bounces: u32) -> f64 {
    power as f64 * max_bounces as f64
}

/// The scale of 64-bit fixed-point sums whose magnitude stays below `bound`: the power of two that puts `bound`
/// in [2^61, 2^62) (at least a factor of two of headroom below i64's 2^63). Every sum is exact to 1 / scale, so
/// its precision is about `bound` / 2^61, and its order of addition does not matter.
pub fn fixed_point_scale(bound: f64) -> f32 {
    let exponent = (61.0 - bound.max(1e-30).log2()).ceil().clamp(-120.0, 120.0);
    2f64.powf(exponent) as f32
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct InjectPush {
    grid: LgvGrid,
    slots: u32,
    scale: f32,
    _pad: [u32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GeometryPush {
    grid: LgvGrid,
    scale: f32,
    stride: u32,
    _pad: [u32; 2],
}

/// The geometry volume samples at most this many texels per cube face side: a surfel per cell face is plenty.
const GEOMETRY_SAMPLES: u32 = 128;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ResolvePush {
    cells: u32,
    corners: u32,
    inv_light_scale: f32,
    inv_geometry_scale: f32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PropagatePush {
    grid: LgvGrid,
    occlusion: u32,
    _pad: [u32; 3],
}

/// IMPOSTOR_BINDING of lgv_geometry.comp.
const IMPOSTOR_BINDING: u32 = 12;

/// Bytes of a cell: 3 channels x 4 SH coefficients, as floats (4 bytes) or fixed point (8).
const CELL_FLOATS: u64 = 12;

pub struct Lgv {
    ctx: Arc<Context>,
    pub grid: LgvGrid,
    iterations: u32,
    occlusion: bool,
    inject: ComputePipeline,
    geometry: ComputePipeline,
    resolve: ComputePipeline,
    propagate: ComputePipeline,
    injected_fixed: Buffer,
    blocking_fixed: Buffer,
    blocking: Buffer,
    steps: [Buffer; 2],
    /// The result: per cell, the SH (vec4) of R, G and B.
    pub accumulated: Buffer,
    light_scale: f32,
    geometry_scale: f32,
}

impl Lgv {
    /// An LGV over `bounds`. `flux_bound` bounds the diffusely reflected flux of all photon records together (W,
    /// any channel: [`flux_bound`]); `impostors` (for the geometry volume's fixed-point range) must be those
    /// `record` gets.
    pub fn new(
        ctx: &Arc<Context>,
        bounds: &Bounds,
        grid: LgvGrid,
        settings: &LgvSettings,
        flux_bound: f64,
        impostors: &Impostors,
    ) -> Result<Self> {
        let cells = grid.cell_count() as u64;
        let corners = grid.corner_count() as u64;
        grid.ensure_fits(ctx, "an LGV", cells * CELL_FLOATS * 8)?;
        // A VPL's SH coefficients are at most C1 / pi of its flux in magnitude.
        let light_scale =
            fixed_point_scale(flux_bound * crate::sh::C1 as f64 / std::f64::consts::PI);
        // A texel's blocking is at most C1 (footprint / MIN_VIEW_COSINE) / s^2 (lgv_geometry.comp), the farthest
        // texel seeing at most the scene's diagonal.
        let diagonal = (bounds.max - bounds.min).length().max(1e-3) as f64;
        let footprint = 2.0 * diagonal / impostors.resolution() as f64;
        let texel_bound =
            crate::sh::C1 as f64 * footprint * footprint / 0.05 / (grid.cell_size() as f64).powi(2);
        let texels = 6.0 * impostors.cube_count() as f64 * (impostors.resolution() as f64).powi(2);
        let geometry_scale = fixed_point_scale(texel_bound * texels);

        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let buffer = |name: &str, bytes: u64, usage: vk::BufferUsageFlags| {
            Buffer::new(ctx, name, bytes, storage | usage, MemoryLocation::GpuOnly)
        };
        let fill = vk::BufferUsageFlags::TRANSFER_DST;
        let readable = vk::BufferUsageFlags::TRANSFER_SRC;
        let grid_bytes = cells * CELL_FLOATS * 4;
        let pipeline = |shader: &str, bindings: &[Binding], push: usize| {
            ComputePipeline::new(ctx, shader, bindings, push as u32, &[])
        };
        let buffers = |n: u32| -> Vec<Binding> { (0..n).map(Binding::storage_buffer).collect() };
        let mut geometry_bindings = SceneGpu::bindings(&[7]);
        geometry_bindings.extend(Impostors::bindings(IMPOSTOR_BINDING));
        Ok(Self {
            inject: pipeline(
                "lgv_inject.comp",
                &buffers(2),
                std::mem::size_of::<InjectPush>(),
            )?,
            geometry: pipeline(
                "lgv_geometry.comp",
                &geometry_bindings,
                std::mem::size_of::<GeometryPush>(),
            )?,
            resolve: pipeline(
                "lgv_resolve.comp",
                &buffers(5),
                std::mem::size_of::<ResolvePush>(),
            )?,
            propagate: pipeline(
                "lgv_propagate.comp",
                &buffers(4),
                std::mem::size_of::<PropagatePush>(),
            )?,
            injected_fixed: buffer(
                "lgv injected (fixed point)",
                2 * grid_bytes,
                fill | readable,
            )?,
            blocking_fixed: buffer("lgv geometry (fixed point)", corners * 4 * 8, fill)?,
            blocking: buffer("lgv geometry", corners * 4 * 4, readable)?,
            // Steps keep a fourth vec4 per cell: the send normalisers (lgv.glsl).
            steps: [
                buffer("lgv step A", grid_bytes / 3 * 4, readable)?,
                buffer("lgv step B", grid_bytes / 3 * 4, readable)?,
            ],
            accumulated: buffer("lgv accumulated", grid_bytes, readable)?,
            iterations: settings.steps(&grid),
            occlusion: settings.occlusion,
            light_scale,
            geometry_scale,
            grid,
            ctx: ctx.clone(),
        })
    }

    /// Injects the records of batch `batch` of `photons` (ComputeRead-ready); the first batch starts from an
    /// empty volume, later ones add to it. Call [`Lgv::propagate`] after the last.
    pub fn inject(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        photons: &PhotonTracer,
        batch: u32,
    ) {
        let ctx = &self.ctx;
        timer.begin(cmd, "lgv inject");
        self.injected_fixed.record_batch_sum(cmd, batch);
        let push = InjectPush {
            grid: self.grid,
            slots: photons.slots(batch),
            scale: self.light_scale,
            _pad: [0; 2],
        };
        let writes = DescriptorWrites::new()
            .storage_buffer(0, photons.records())
            .storage_buffer(1, &self.injected_fixed);
        dispatch_rows(
            ctx,
            &self.inject,
            cmd,
            &writes,
            bytemuck::bytes_of(&push),
            push.slots,
        );
        timer.end(cmd);
    }

    /// Builds the geometry volume from `impostors` (ComputeSampled) and propagates what [`Lgv::inject`]
    /// gathered; leaves `accumulated` ComputeWrite.
    pub fn propagate(
        &self,
        cmd: vk::CommandBuffer,
        timer: &mut GpuTimer,
        gpu: &SceneGpu,
        impostors: &Impostors,
    ) {
        let ctx = &self.ctx;
        timer.begin(cmd, "lgv geometry");
        self.blocking_fixed
            .record_zero(cmd, Access::ComputeReadWrite);
        if self.occlusion {
            let res = impostors.resolution();
            let stride = res.div_ceil(GEOMETRY_SAMPLES);
            let push = GeometryPush {
                grid: self.grid,
                scale: self.geometry_scale,
                stride,
                _pad: [0; 2],
            };
            let writes = impostors.bind(
                gpu.bind(DescriptorWrites::new().storage_buffer(7, &self.blocking_fixed)),
                IMPOSTOR_BINDING,
            );
            let samples = res.div_ceil(stride);
            self.geometry.dispatch(
                cmd,
                &writes,
                bytemuck::bytes_of(&push),
                [samples, samples, 6 * impostors.cube_count()],
                [8, 8, 1],
            );
        }
        timer.end(cmd);

        timer.begin(cmd, "lgv propagate");
        for b in [&self.injected_fixed, &self.blocking_fixed] {
            buffer_barrier(ctx, cmd, b, Access::ComputeReadWrite, Access::ComputeRead);
        }
        let push = ResolvePush {
            cells: self.grid.cell_count(),
            corners: self.grid.corner_count(),
            inv_light_scale: 1.0 / self.light_scale,
            inv_geometry_scale: 1.0 / self.geometry_scale,
        };
        let writes = DescriptorWrites::new()
            .storage_buffer(0, &self.injected_fixed)
            .storage_buffer(1, &self.steps[0])
            .storage_buffer(2, &self.accumulated)
            .storage_buffer(3, &self.blocking_fixed)
            .storage_buffer(4, &self.blocking);
        self.resolve.dispatch(
            cmd,
            &writes,
            bytemuck::bytes_of(&push),
            [push.cells.max(push.corners), 1, 1],
            [64, 1, 1],
        );
        buffer_barrier(
            ctx,
            cmd,
            &self.blocking,
            Access::ComputeWrite,
            Access::ComputeRead,
        );
        for i in 0..self.iterations as usize {
            let (from, to) = (&self.steps[i % 2], &self.steps[(i + 1) % 2]);
            buffer_barrier(ctx, cmd, from, Access::ComputeWrite, Access::ComputeRead);
            // The target was the previous step's source: its reads finish before it is overwritten.
            buffer_barrier(ctx, cmd, to, Access::ComputeRead, Access::ComputeWrite);
            buffer_barrier(
                ctx,
                cmd,
                &self.accumulated,
                Access::ComputeReadWrite,
                Access::ComputeReadWrite,
            );
            let push = PropagatePush {
                grid: self.grid,
                occlusion: (self.occlusion && i > 0) as u32,
                _pad: [0; 3],
            };
            let writes = DescriptorWrites::new()
                .storage_buffer(0, from)
                .storage_buffer(1, to)
                .storage_buffer(2, &self.accumulated)
                .storage_buffer(3, &self.blocking);
            self.propagate.dispatch(
                cmd,
                &writes,
                bytemuck::bytes_of(&push),
                self.grid.dims().into(),
                [4, 4, 4],
            );
        }
        timer.end(cmd);
    }

    /// What the composite and specular passes read.
    pub fn lookup(&self) -> LgvLookup<'_> {
        LgvLookup {
            grid: self.grid,
            cells: &self.accumulated,
            mode: LgvMode::Propagated,
        }
    }

    /// The accumulated grid after the last submitted [`Lgv::record`]: per cell, the SH of R, G and B.
    pub fn read_accumulated(&self) -> Result<Vec<[Vec4; 3]>> {
        let bytes = self.accumulated.read_back(Access::ComputeReadWrite)?;
        let floats: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(floats
            .chunks_exact(12)
            .map(|c| [0, 1, 2].map(|k| Vec4::from_slice(&c[4 * k..4 * k + 4])))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_the_bounds_with_a_cell_of_margin() {
        let bounds = Bounds {
            min: Vec3::new(-1.0, 0.0, -0.5),
            max: Vec3::new(1.0, 1.0, 0.5),
        };
        let g = LgvGrid::over(&bounds, 8).unwrap();
        assert_eq!(g.cell_size(), 0.25);
        assert_eq!(g.dims(), UVec3::new(10, 6, 6));
        assert!(g.origin().cmple(bounds.min - 0.25).all());
        let far = g.origin() + g.dims().as_vec3() * g.cell_size();
        assert!(far.cmpge(bounds.max + 0.25).all());
        // A flat scene still gets cells across its thin axis.
        let flat = Bounds {
            min: Vec3::ZERO,
            max: Vec3::new(2.0, 0.0, 2.0),
        };
        assert_eq!(LgvGrid::over(&flat, 4).unwrap().dims(), UVec3::new(6, 3, 6));
        assert!(LgvGrid::over(&bounds, 0).is_err());
    }

    #[test]
    fn fixed_point_scale_leaves_headroom_and_precision() {
        for bound in [1e-6, 1.0, 1234.5, 1e12] {
            let scale = fixed_point_scale(bound) as f64;
            assert!(bound * scale < 2f64.powi(62) && bound * scale >= 2f64.powi(61));
            assert_eq!(scale.log2().fract(), 0.0, "a power of two");
        }
    }
}
