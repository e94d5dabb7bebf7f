//! A bounding volume hierarchy over the scene's triangles for exact ray tracing (the reference path tracer and
//! the `exact` photon tracer). obvhs builds it (PLOC, reinsertion, leaf collapse); it is flattened here into the
//! GPU layout that `glsl/common/bvh.glsl` traverses. [`Bvh::intersect`] is the same traversal on the CPU.

use super::Vertex;
use crate::random::SplitMix64;
use bytemuck::Zeroable;
use glam::Vec3;
use obvhs::aabb::Aabb;
use std::time::Duration;

/// Deepest level a leaf may sit at (the root is level 0). Traversal pushes at most one node per level, so a
/// stack of this size (`BVH_STACK_SIZE` in bvh.glsl) cannot overflow. [`Bvh::build`] turns any subtree that
/// reaches this level into one leaf, which only pathological inputs (exponentially spaced triangles) need.
pub const MAX_DEPTH: usize = 64;

/// Below this |determinant| a ray counts as parallel to a triangle; 1/det then stays finite (no NaN from 0 * inf).
const MIN_DET: f32 = 1e-30;

/// Direction components smaller than this (the least normal float) are replaced by it before inverting: slab
/// distances never become NaN (0 * inf), and a zero component still gives a slab of practically infinite reach.
const MIN_DIR: f32 = f32::MIN_POSITIVE;

/// Slab exits are pushed out by 1 + 2 gamma(3) (Ize, "Robust BVH ray traversal") so that rounding cannot make a
/// ray miss the flat box of an axis-aligned triangle it hits.
const SLAB_EXIT_SCALE: f32 = 1.000_000_4;

/// One node: its box and either its children or its triangles.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BvhNode {
    pub min: [f32; 3],
    /// Inner node: index of its first child; the second child follows it. Leaf: its first triangle.
    pub left_or_first: u32,
    pub max: [f32; 3],
    /// Leaf: its number of triangles. Inner node: 0.
    pub count: u32,
}

impl BvhNode {
    /// Children always follow their parent, so index 0 names no child: count 0 with left_or_first 0 is the empty
    /// leaf, the root of a BVH without triangles.
    pub fn is_leaf(&self) -> bool {
        self.count > 0 || self.left_or_first == 0
    }
}

/// The flattened BVH; node 0 is the root.
#[derive(Clone, Debug)]
pub struct Bvh {
    pub nodes: Vec<BvhNode>,
    /// Three vec4 per triangle, in leaf order: (v0, index as u32 bits), (v1 - v0, 0), (v2 - v0, 0), where index
    /// is the triangle's position in the list [`Bvh::build`] was given. Triangles without a plane (edges from v0
    /// (nearly) parallel) are left out: no ray hits them.
    pub triangles: Vec<[f32; 4]>,
}

/// A ray's hit (`RayHit` of bvh.glsl): the point is v0 + u (v1 - v0) + v (v2 - v0) = origin + t dir.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RayHit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    /// Index into the triangle list the BVH was built from; [`MISS`] in GPU results of rays that hit nothing.
    pub triangle: u32,
}

/// `RayHit::triangle` of a miss (`BVH_MISS` in bvh.glsl).
pub const MISS: u32 = u32::MAX;

impl RayHit {
    pub fn is_hit(&self) -> bool {
        self.triangle != MISS
    }
}

impl Bvh {
    pub fn build(vertices: &[Vertex], triangles: &[[u32; 3]]) -> Bvh {
        let corners = |t: &[u32; 3]| t.map(|i| Vec3::from(vertices[i as usize].position));
        let kept: Vec<u32> = (0..triangles.len() as u32)
            .filter(|&i| {
                let [v0, v1, v2] = corners(&triangles[i as usize]);
                has_plane(v1 - v0, v2 - v0)
            })
            .collect();
        if kept.is_empty() {
            return Bvh {
                nodes: vec![BvhNode::zeroed()],
                triangles: Vec::new(),
            };
        }
        let boxes: Vec<Aabb> = kept
            .iter()
            .map(|&i| {
                let mut aabb = Aabb::empty();
                for p in corners(&triangles[i as usize]) {
                    aabb.extend(p.to_array().into());
                }
                aabb
            })
            .collect();
        // PLOC merges one pair per pass where neighbouring boxes cost exactly the same (a row of equal triangles,
        // a stack of copies): quadratic, minutes for 10^5 triangles. Boxes grown by a different tiny amount each
        // break the ties; a larger box is still a correct one.
        let scene = boxes.iter().fold(Aabb::empty(), |all, b| all.union(b));
        let floor = 1e-3 * scene.diagonal().length();
        let boxes: Vec<Aabb> = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let grow = 1e-5 * SplitMix64(i as u64).next_f32() * (b.diagonal().length() + floor);
                Aabb::new(b.min - grow, b.max + grow)
            })
            .collect();
        // The builder's own timing (its last argument) is not needed.
        let tree = obvhs::bvh2::builder::build_bvh2(
            &boxes,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );

        let mut bvh = Bvh {
            nodes: vec![BvhNode::zeroed()],
            triangles: Vec::with_capacity(triangles.len() * 3),
        };
        // (node of `tree`, its slot in `bvh.nodes`, its level): depth first, both children of a node side by side.
        let mut todo = vec![(0usize, 0usize, 0usize)];
        while let Some((source, slot, level)) = todo.pop() {
            let node = &tree.nodes[source];
            let (left_or_first, count) = if node.is_leaf() || level == MAX_DEPTH {
                let first = bvh.triangles.len() / 3;
                for p in subtree_primitives(&tree, source) {
                    let index = kept[p as usize];
                    bvh.triangles
                        .extend(triangle_record(corners(&triangles[index as usize]), index));
                }
                (first, bvh.triangles.len() / 3 - first)
            } else {
                let left = bvh.nodes.len();
                bvh.nodes.extend([BvhNode::zeroed(); 2]);
                let child = node.first_index as usize;
                todo.push((child + 1, left + 1, level + 1));
                todo.push((child, left, level + 1));
                (left, 0)
            };
            let aabb = node.aabb();
            bvh.nodes[slot] = BvhNode {
                min: aabb.min.to_array(),
                left_or_first: left_or_first as u32,
                max: aabb.max.to_array(),
                count: count as u32,
            };
        }
        bvh
    }

    /// Closest hit with t in (0, t_max), by the traversal of bvh.glsl: near child first, one stack entry per level.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<RayHit> {
        let inv_dir = safe_inverse(dir);
        let mut best: Option<RayHit> = None;
        let mut t_best = t_max;
        let mut stack = [0usize; MAX_DEPTH];
        let mut sp = 0;
        let mut index = 0;
        loop {
            let node = &self.nodes[index];
            if node.is_leaf() {
                let first = node.left_or_first as usize;
                for record in
                    self.triangles[3 * first..3 * (first + node.count as usize)].chunks_exact(3)
                {
                    if let Some(hit) = intersect_triangle(record, origin, dir, t_best) {
                        t_best = hit.t;
                        best = Some(hit);
                    }
                }
            } else {
                let left = node.left_or_first as usize;
                let entry = |i: usize| box_entry(&self.nodes[i], origin, inv_dir, t_best);
                match (entry(left), entry(left + 1)) {
                    (Some(a), Some(b)) => {
                        let near = if a <= b { left } else { left + 1 };
                        stack[sp] = 2 * left + 1 - near;
                        sp += 1;
                        index = near;
                        continue;
                    }
                    (Some(_), None) => {
                        index = left;
                        continue;
                    }
                    (None, Some(_)) => {
                        index = left + 1;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if sp == 0 {
                return best;
            }
            sp -= 1;
            index = stack[sp];
        }
    }
}

/// Original indices of every primitive under `root` of `tree`.
fn subtree_primitives(tree: &obvhs::bvh2::Bvh2, root: usize) -> Vec<u32> {
    let mut out = Vec::new();
    let mut todo = vec![root];
    while let Some(i) = todo.pop() {
        let node = &tree.nodes[i];
        if node.is_leaf() {
            let first = node.first_index as usize;
            out.extend_from_slice(&tree.primitive_indices[first..first + node.prim_count as usize]);
        } else {
            todo.extend([node.first_index as usize + 1, node.first_index as usize]);
        }
    }
    out
}

/// Whether edges `e1` and `e2` from a corner span a plane: a hit on a triangle without one would have a
/// meaningless t.
fn has_plane(e1: Vec3, e2: Vec3) -> bool {
    e1.cross(e2).length() > 1e-7 * e1.length() * e2.length()
}

/// The three vec4 of one triangle in [`Bvh::triangles`]; zero edges (never hit) for a triangle without a plane.
fn triangle_record([v0, v1, v2]: [Vec3; 3], index: u32) -> [[f32; 4]; 3] {
    let (e1, e2) = (v1 - v0, v2 - v0);
    let (e1, e2) = if has_plane(e1, e2) {
        (e1, e2)
    } else {
        (Vec3::ZERO, Vec3::ZERO)
    };
    [
        v0.extend(f32::from_bits(index)).to_array(),
        e1.extend(0.0).to_array(),
        e2.extend(0.0).to_array(),
    ]
}

fn safe_inverse(dir: Vec3) -> Vec3 {
    Vec3::from_array(dir.to_array().map(|d| {
        if d.abs() < MIN_DIR {
            1.0 / MIN_DIR
        } else {
            1.0 / d
        }
    }))
}

/// Where the ray enters `node`'s box (clamped to 0), when it does so before `t_max`.
fn box_entry(node: &BvhNode, origin: Vec3, inv_dir: Vec3, t_max: f32) -> Option<f32> {
    let t0 = (Vec3::from(node.min) - origin) * inv_dir;
    let t1 = (Vec3::from(node.max) - origin) * inv_dir;
    let near = t0.min(t1).max_element().max(0.0);
    let far = t0.max(t1).min_element() * SLAB_EXIT_SCALE;
    (near <= far && near < t_max).then_some(near)
}

/// Möller-Trumbore with inclusive edge tests (no gaps along shared edges); a hit needs t in (0, t_max).
fn intersect_triangle(record: &[[f32; 4]], origin: Vec3, dir: Vec3, t_max: f32) -> Option<RayHit> {
    let v0 = Vec3::from_slice(&record[0]);
    let (e1, e2) = (Vec3::from_slice(&record[1]), Vec3::from_slice(&record[2]));
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < MIN_DET {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = origin - v0;
    let u = s.dot(p) * inv_det;
    let q = s.cross(e1);
    let v = dir.dot(q) * inv_det;
    let t = e2.dot(q) * inv_det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && t < t_max).then(|| RayHit {
        t,
        u,
        v,
        triangle: record[0][3].to_bits(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SplitMix64 as Rng;

    fn vertex(position: Vec3) -> Vertex {
        Vertex {
            position: position.into(),
            normal: [0.0, 0.0, 1.0],
            uv: [0.0; 2],
            material: 0,
            color: [1.0; 4],
            tangent: [1.0, 0.0, 0.0, 1.0],
            uv1: [0.0; 2],
        }
    }

    /// Vertices and triangles from triangle corners.
    fn mesh(corners: &[[Vec3; 3]]) -> (Vec<Vertex>, Vec<[u32; 3]>) {
        let vertices = corners.iter().flatten().map(|&p| vertex(p)).collect();
        let triangles = (0..corners.len() as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        (vertices, triangles)
    }

    fn brute_force(
        vertices: &[Vertex],
        triangles: &[[u32; 3]],
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
    ) -> Option<RayHit> {
        let mut best = None;
        let mut t_best = t_max;
        for (i, t) in triangles.iter().enumerate() {
            let corners = t.map(|v| Vec3::from(vertices[v as usize].position));
            if let Some(hit) =
                intersect_triangle(&triangle_record(corners, i as u32), origin, dir, t_best)
            {
                t_best = hit.t;
                best = Some(hit);
            }
        }
        best
    }

    /// Asserts that the BVH's closest hit is brute force's for every ray, and that some rays hit.
    fn assert_matches_brute_force(
        vertices: &[Vertex],
        triangles: &[[u32; 3]],
        rays: &[(Vec3, Vec3, f32)],
    ) {
        let bvh = Bvh::build(vertices, triangles);
        let mut hits = 0;
        for &(o, d, t_max) in rays {
            let got = bvh.intersect(o, d, t_max);
            assert_eq!(
                got,
                brute_force(vertices, triangles, o, d, t_max),
                "ray {o} {d} {t_max}"
            );
            if let Some(h) = got {
                assert!(h.t.is_finite() && h.u.is_finite() && h.v.is_finite());
                hits += 1;
            }
        }
        assert!(
            hits > rays.len() / 10,
            "only {hits} of {} rays hit",
            rays.len()
        );
    }

    /// Level of the deepest leaf, and every triangle index in leaf order.
    fn depth_and_leaf_triangles(bvh: &Bvh) -> (usize, Vec<u32>) {
        let (mut deepest, mut seen) = (0, Vec::new());
        let mut todo = vec![(0usize, 0usize)];
        while let Some((i, level)) = todo.pop() {
            let n = &bvh.nodes[i];
            if n.is_leaf() {
                deepest = deepest.max(level);
                let first = n.left_or_first as usize;
                for k in first..first + n.count as usize {
                    seen.push(bvh.triangles[3 * k][3].to_bits());
                }
            } else {
                let l = n.left_or_first as usize;
                todo.extend([(l, level + 1), (l + 1, level + 1)]);
            }
        }
        (deepest, seen)
    }

    fn random_soup(rng: &mut Rng, count: usize) -> Vec<[Vec3; 3]> {
        (0..count)
            .map(|_| {
                let c = rng.in_box(Vec3::splat(-1.0), Vec3::splat(1.0));
                let size = 0.02 + 0.2 * rng.next_f32();
                [c, c + size * rng.direction(), c + size * rng.direction()]
            })
            .collect()
    }

    #[test]
    fn closest_hit_equals_brute_force_on_a_random_soup() {
        let mut rng = Rng(1);
        let (vertices, triangles) = mesh(&random_soup(&mut rng, 2000));
        let rays: Vec<_> = (0..4000)
            .map(|i| {
                let o = rng.in_box(Vec3::splat(-1.5), Vec3::splat(1.5));
                let t_max = if i % 4 == 0 {
                    rng.next_f32()
                } else {
                    f32::INFINITY
                };
                (o, rng.direction(), t_max)
            })
            .collect();
        assert_matches_brute_force(&vertices, &triangles, &rays);
    }

    fn glass_mirror() -> crate::scene::Scene {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/scenes/CornellBox-GlassMirror-nvpro/cornellBox.khr.gltf"
        );
        crate::scene::load(std::path::Path::new(path)).expect("test scene")
    }

    #[test]
    fn closest_hit_equals_brute_force_in_a_cornell_box_also_along_the_axes() {
        let scene = glass_mirror();
        let triangles = scene.triangles();
        let (min, max) = (scene.bounds.min, scene.bounds.max);
        let mut rng = Rng(2);
        let axes = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
        let rays: Vec<_> = (0..3000)
            .map(|i| {
                let o = rng.in_box(min, max);
                let d = if i % 3 == 0 {
                    axes[i % 6]
                } else {
                    rng.direction()
                };
                (o, d, f32::INFINITY)
            })
            .collect();
        assert_matches_brute_force(&scene.vertices, &triangles, &rays);
    }

    #[test]
    fn every_triangle_with_a_plane_is_in_exactly_one_leaf() {
        let scene = glass_mirror();
        let triangles = scene.triangles();
        let bvh = Bvh::build(&scene.vertices, &triangles);
        let (deepest, mut seen) = depth_and_leaf_triangles(&bvh);
        assert!(deepest <= MAX_DEPTH);
        assert_eq!(seen.len() * 3, bvh.triangles.len());
        seen.sort_unstable();
        let with_plane = (0..triangles.len() as u32).filter(|&i| {
            let [a, b, c] =
                triangles[i as usize].map(|v| Vec3::from(scene.vertices[v as usize].position));
            has_plane(b - a, c - a)
        });
        assert!(seen.iter().copied().eq(with_plane));
    }

    #[test]
    fn rows_and_stacks_of_equal_triangles_build_quickly() {
        // Exact ties in PLOC's merge costs made these quadratic: minutes for 10^5 triangles.
        let row: Vec<[Vec3; 3]> = (0..50_000)
            .map(|i| {
                let x = i as f32;
                [
                    Vec3::new(x, 0.0, 0.0),
                    Vec3::new(x + 0.5, 0.0, 0.0),
                    Vec3::new(x, 0.5, 0.0),
                ]
            })
            .collect();
        let stack = vec![[Vec3::ZERO, Vec3::X, Vec3::Y]; 50_000];
        for corners in [row, stack] {
            let (vertices, triangles) = mesh(&corners);
            let started = std::time::Instant::now();
            let bvh = Bvh::build(&vertices, &triangles);
            assert_eq!(bvh.triangles.len(), 3 * corners.len());
            assert!(
                started.elapsed().as_secs_f32() < 10.0,
                "{:?}",
                started.elapsed()
            );
        }
    }

    #[test]
    fn an_empty_triangle_list_is_one_empty_leaf_that_nothing_hits() {
        let bvh = Bvh::build(&[], &[]);
        assert_eq!(bvh.nodes.len(), 1);
        assert!(bvh.nodes[0].is_leaf() && bvh.nodes[0].count == 0);
        assert!(bvh.triangles.is_empty());
        assert_eq!(bvh.intersect(Vec3::ZERO, Vec3::X, f32::INFINITY), None);
    }

    #[test]
    fn degenerate_triangles_are_never_hit_and_do_not_disturb_the_others() {
        let (a, b) = (Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 0.0));
        let corners = [
            [a, a, b],             // repeated corner
            [a, (a + b) * 0.5, b], // collinear
            [Vec3::ZERO; 3],       // a point
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(2.0, -1.0, 1.0),
                Vec3::new(-1.0, 2.0, 1.0),
            ],
        ];
        let (vertices, triangles) = mesh(&corners);
        let bvh = Bvh::build(&vertices, &triangles);
        assert_eq!(
            bvh.triangles.len(),
            3,
            "only the real triangle is in the tree"
        );
        // Straight through the line of the degenerate ones, to the real triangle behind them.
        let hit = bvh
            .intersect(Vec3::new(0.0, 0.0, -1.0), Vec3::Z, f32::INFINITY)
            .unwrap();
        assert_eq!((hit.triangle, hit.t), (3, 2.0));
        // In the plane of the degenerate ones, along their line.
        assert_eq!(bvh.intersect(a * 2.0, b - a, f32::INFINITY), None);
        let mut rng = Rng(3);
        let rays: Vec<_> = (0..2000)
            .map(|_| {
                let o = rng.in_box(Vec3::splat(-2.0), Vec3::splat(2.0));
                let target = rng.in_box(Vec3::new(-1.5, -1.5, 0.0), Vec3::new(2.5, 2.5, 1.0));
                (o, target - o, f32::INFINITY)
            })
            .collect();
        assert_matches_brute_force(&vertices, &triangles, &rays);
    }

    #[test]
    fn zero_direction_components_and_zero_directions_give_no_nan() {
        let mut rng = Rng(4);
        let (vertices, triangles) = mesh(&random_soup(&mut rng, 500));
        let bvh = Bvh::build(&vertices, &triangles);
        for _ in 0..500 {
            let o = rng.in_box(Vec3::splat(-1.5), Vec3::splat(1.5));
            for d in [Vec3::X, -Vec3::Y, Vec3::new(0.0, 1.0, 1.0), Vec3::ZERO] {
                if let Some(h) = bvh.intersect(o, d, f32::INFINITY) {
                    assert!(h.t > 0.0 && h.t.is_finite() && h.u.is_finite() && h.v.is_finite());
                }
            }
        }
        assert_eq!(bvh.intersect(Vec3::ZERO, Vec3::ZERO, f32::INFINITY), None);
    }

    #[test]
    fn a_tree_deeper_than_the_stack_is_cut_to_max_depth_and_still_exact() {
        // Tiny triangles at exponentially growing distances cluster into a chain as deep as their count.
        let corners: Vec<_> = (0..600)
            .map(|i| {
                let c = Vec3::new(1.15f32.powi(i), 0.0, 0.0);
                [c, c + Vec3::Y * 0.01, c + Vec3::Z * 0.01]
            })
            .collect();
        let (vertices, triangles) = mesh(&corners);
        let bvh = Bvh::build(&vertices, &triangles);
        let (deepest, seen) = depth_and_leaf_triangles(&bvh);
        assert_eq!(deepest, MAX_DEPTH, "the chain is deeper than the limit");
        assert_eq!(seen.len(), corners.len());
        let rays: Vec<_> = corners
            .iter()
            .map(|c| {
                (
                    c[0] + Vec3::new(0.0, 0.002, 0.002) - Vec3::X,
                    Vec3::X,
                    f32::INFINITY,
                )
            })
            .collect();
        assert_matches_brute_force(&vertices, &triangles, &rays);
    }

    #[test]
    fn the_gpu_traversal_has_the_stack_depth_and_tolerances_of_the_cpu_one() {
        let glsl = include_str!("../../glsl/common/bvh.glsl");
        for constant in [
            format!("const uint BVH_STACK_SIZE = {MAX_DEPTH}u;"),
            format!("const float BVH_MIN_DET = {MIN_DET:e};"),
            format!("const float BVH_MIN_DIR = {MIN_DIR:e};"),
            format!("const float BVH_SLAB_EXIT_SCALE = {SLAB_EXIT_SCALE};"),
        ] {
            assert!(glsl.contains(&constant), "bvh.glsl lacks `{constant}`");
        }
    }
}
