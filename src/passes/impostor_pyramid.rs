//! The impostors' min pyramid (compute, glsl/impostor_pyramid.comp): above every cube face's texels, levels of
//! half the resolution each, down to one block, each block holding the nearest distance its texels hold (a min
//! mipmap, as in the maximum mipmaps of Tevs, Ihrke and Seidel 2008, "Maximum mipmaps for fast, accurate, and
//! scalable dynamic height field rendering"). The `pyramid` tracer (glsl/common/tracer_pyramid.glsl) reads it to
//! skip stretches of a ray that no stored surface comes near, in O(log n) fetches. Entry p of level l is a vec4:
//! the nearest distances of its four children at level l - 1 (level 1: four texels), so one fetch answers for a
//! block and its three siblings. One storage buffer: a header (levels, entries per face, where each level starts
//! in a face), then every face's levels 1.. in turn.

use crate::vk::{
    buffer_barrier, vk, Access, Binding, Buffer, ComputePipeline, Context, DescriptorWrites,
};
use anyhow::{ensure, Result};
use std::sync::Arc;

/// Levels above the texels the header has room for (a face of 2^16 texels a side).
const MAX_LEVELS: u32 = 16;

/// The buffer's header as the shaders read it ([`PyramidLayout::header`]).
type Header = [u32; 4 + MAX_LEVELS as usize];

/// Where each level of one face's pyramid lies in its entries (a vec4 each).
#[derive(Clone, Debug, PartialEq)]
pub struct PyramidLayout {
    /// Texels per side of level 0.
    pub resolution: u32,
    /// Start of level l within a face's entries, for l in 1..=top (index 0 unused).
    pub offsets: Vec<u32>,
    /// Entries per face: levels 1..=top.
    pub per_face: u32,
}

impl PyramidLayout {
    pub fn new(resolution: u32) -> Result<Self> {
        ensure!(resolution > 0, "impostor pyramid of a face without texels");
        let mut offsets = vec![0];
        let mut per_face = 0;
        let mut level = 1;
        while Self::size_at(resolution, level - 1) > 1 {
            ensure!(
                level <= MAX_LEVELS,
                "impostor pyramid of {resolution} texels a side: more than {MAX_LEVELS} levels"
            );
            offsets.push(per_face);
            per_face += Self::size_at(resolution, level).pow(2);
            level += 1;
        }
        Ok(Self {
            resolution,
            offsets,
            per_face,
        })
    }

    /// Blocks per side at `level` (a partial block at the edge counts as one).
    fn size_at(resolution: u32, level: u32) -> u32 {
        resolution.div_ceil(1 << level)
    }

    pub fn size(&self, level: u32) -> u32 {
        Self::size_at(self.resolution, level)
    }

    /// Levels above the texels (the last is one block a side).
    pub fn top(&self) -> u32 {
        self.offsets.len() as u32 - 1
    }

    /// The header of the buffer as the shaders read it: (top, entries per face, 0, 0), then the 16 level offsets.
    pub fn header(&self) -> Header {
        let mut header: Header = [0; 4 + MAX_LEVELS as usize];
        header[0] = self.top();
        header[1] = self.per_face;
        header[4..4 + self.offsets.len()].copy_from_slice(&self.offsets);
        header
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    level: u32,
    resolution: u32,
}

pub struct ImpostorPyramid {
    ctx: Arc<Context>,
    /// None: an empty pyramid (header only, no levels), bound where no pyramid is read.
    pipeline: Option<ComputePipeline>,
    pub buffer: Buffer,
    layout: PyramidLayout,
    faces: u32,
}

impl ImpostorPyramid {
    /// The pyramid over `faces` faces of `resolution` texels a side.
    pub fn new(ctx: &Arc<Context>, resolution: u32, faces: u32) -> Result<Self> {
        let layout = PyramidLayout::new(resolution)?;
        let pipeline = ComputePipeline::new(
            ctx,
            "impostor_pyramid.comp",
            &[Binding::sampled(0, 1), Binding::storage_buffer(1)],
            std::mem::size_of::<Push>() as u32,
            &[],
        )?;
        let entries = layout.per_face as usize * faces as usize;
        Self::with_layout(ctx, layout, faces, entries, Some(pipeline))
    }

    /// Bytes of the pyramid over `faces` faces of `resolution` texels a side (for the frame's memory estimate).
    pub fn bytes(resolution: u32, faces: u64) -> u64 {
        let per_face = PyramidLayout::new(resolution).map_or(0, |l| l.per_face as u64);
        std::mem::size_of::<Header>() as u64
            + std::mem::size_of::<[f32; 4]>() as u64 * per_face * faces
    }

    /// A header without levels: the binding of impostors that no pyramid tracer reads.
    pub fn empty(ctx: &Arc<Context>) -> Result<Self> {
        Self::with_layout(ctx, PyramidLayout::new(1)?, 0, 0, None)
    }

    fn with_layout(
        ctx: &Arc<Context>,
        layout: PyramidLayout,
        faces: u32,
        entries: usize,
        pipeline: Option<ComputePipeline>,
    ) -> Result<Self> {
        let mut data = bytemuck::cast_slice(&layout.header()).to_vec();
        data.resize(
            data.len() + std::mem::size_of::<[f32; 4]>() * entries.max(1),
            0,
        );
        let buffer = Buffer::with_data(
            ctx,
            "impostor pyramid",
            &data,
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            buffer,
            layout,
            faces,
        })
    }

    /// Whether [`ImpostorPyramid::record`] builds levels (not an empty pyramid).
    pub fn is_built(&self) -> bool {
        self.pipeline.is_some()
    }

    /// Builds every level from `distances` (the cube distance maps, ComputeSampled, read with `sampler`), one
    /// dispatch a level; leaves the buffer ComputeWrite.
    pub fn record(&self, cmd: vk::CommandBuffer, distances: vk::ImageView, sampler: vk::Sampler) {
        let Some(pipeline) = &self.pipeline else {
            return;
        };
        let writes = DescriptorWrites::new()
            .sampled(0, &[(distances, sampler)])
            .storage_buffer(1, &self.buffer);
        for level in 1..=self.layout.top() {
            if level > 1 {
                // Each level reads the one below.
                buffer_barrier(
                    &self.ctx,
                    cmd,
                    &self.buffer,
                    Access::ComputeWrite,
                    Access::ComputeReadWrite,
                );
            }
            let push = Push {
                level,
                resolution: self.layout.resolution,
            };
            let n = self.layout.size(level);
            pipeline.dispatch(
                cmd,
                &writes,
                bytemuck::bytes_of(&push),
                [n, n, self.faces],
                [8, 8, 1],
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The levels above `texels` (one face, rows first) as the GPU builds them: level l's entries in the order of
    /// its offsets, each the nearest distances of its four children (a partial block repeating its last).
    fn build_on_cpu(layout: &PyramidLayout, texels: &[f32]) -> Vec<[f32; 4]> {
        let mut levels = vec![[0.0; 4]; layout.per_face as usize];
        for level in 1..=layout.top() {
            let (n, below) = (layout.size(level), layout.size(level - 1));
            for y in 0..n {
                for x in 0..n {
                    let mut entry = [0.0; 4];
                    for (i, (dx, dy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                        let (cx, cy) = ((2 * x + dx).min(below - 1), (2 * y + dy).min(below - 1));
                        entry[i] = if level == 1 {
                            texels[(cy * below + cx) as usize]
                        } else {
                            let child = levels
                                [(layout.offsets[level as usize - 1] + cy * below + cx) as usize];
                            child.into_iter().fold(f32::MAX, f32::min)
                        };
                    }
                    levels[(layout.offsets[level as usize] + y * n + x) as usize] = entry;
                }
            }
        }
        levels
    }

    #[test]
    fn the_levels_of_a_face_follow_each_other_down_to_one_block() {
        for resolution in [1u32, 2, 5, 64, 100, 128] {
            let layout = PyramidLayout::new(resolution).unwrap();
            assert_eq!(layout.size(layout.top()), 1, "{resolution}");
            let mut next = 0;
            for level in 1..=layout.top() {
                assert_eq!(layout.offsets[level as usize], next, "{resolution}");
                next += layout.size(level).pow(2);
            }
            assert_eq!(next, layout.per_face);
        }
        assert_eq!(PyramidLayout::new(128).unwrap().top(), 7);
        assert_eq!(PyramidLayout::new(1).unwrap().top(), 0);
        assert!(PyramidLayout::new(0).is_err());
    }

    /// The nearest distance over the texels of block (x, y) of `level`, by brute force.
    fn nearest_texel(texels: &[f32], resolution: u32, level: u32, x: u32, y: u32) -> f32 {
        let side = 1u32 << level;
        (y * side..((y + 1) * side).min(resolution))
            .flat_map(|ty| (x * side..((x + 1) * side).min(resolution)).map(move |tx| (tx, ty)))
            .map(|(tx, ty)| texels[(ty * resolution + tx) as usize])
            .fold(f32::MAX, f32::min)
    }

    #[test]
    fn an_entry_holds_the_nearest_distance_of_each_child_block() {
        let resolution = 12u32;
        let texels: Vec<f32> = (0..resolution * resolution)
            .map(|i| ((i * 7919) % 113) as f32 + 1.0)
            .collect();
        let layout = PyramidLayout::new(resolution).unwrap();
        let levels = build_on_cpu(&layout, &texels);
        for level in 1..=layout.top() {
            let (n, below) = (layout.size(level), layout.size(level - 1));
            for y in 0..n {
                for x in 0..n {
                    let entry = levels[(layout.offsets[level as usize] + y * n + x) as usize];
                    for (i, (dx, dy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                        let (cx, cy) = ((2 * x + dx).min(below - 1), (2 * y + dy).min(below - 1));
                        let brute = nearest_texel(&texels, resolution, level - 1, cx, cy);
                        assert_eq!(entry[i], brute, "level {level} block ({x}, {y}) child {i}");
                    }
                }
            }
        }
    }
}
