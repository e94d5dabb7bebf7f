//! Per-pass GPU timing: a timestamp query pool and named scopes that also open debug-utils labels.

use super::Context;
use anyhow::Result;
use ash::vk;
use std::sync::Arc;

/// GPU time of one pass of a frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PassTiming {
    pub pass: String,
    /// Milliseconds between the pass's two timestamps; None when the device has no timestamps.
    pub ms: Option<f64>,
}

pub struct GpuTimer {
    ctx: Arc<Context>,
    pool: vk::QueryPool,
    capacity: u32,
    names: Vec<String>,
    open: Option<u32>,
}

impl GpuTimer {
    /// A timer for up to `max_scopes` pass scopes per recording.
    pub fn new(ctx: &Arc<Context>, max_scopes: u32) -> Result<Self> {
        let capacity = max_scopes * 2;
        let pool = unsafe {
            ctx.device.create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(capacity),
                None,
            )?
        };
        ctx.set_name(pool, "pass timestamps");
        // Host reset (hostQueryReset) before recording: queries must be reset before they are written.
        unsafe { ctx.device.reset_query_pool(pool, 0, capacity) };
        Ok(Self {
            ctx: ctx.clone(),
            pool,
            capacity,
            names: Vec::new(),
            open: None,
        })
    }

    /// Opens the scope of pass `name`: a debug label and a top-of-pass timestamp.
    pub fn begin(&mut self, cmd: vk::CommandBuffer, name: &str) {
        assert!(
            self.open.is_none(),
            "pass scope '{name}' opened inside another"
        );
        assert!(
            (self.names.len() as u32) * 2 < self.capacity,
            "more pass scopes than the timer was made for"
        );
        let index = self.names.len() as u32;
        self.names.push(name.to_string());
        self.ctx.begin_label(cmd, name);
        if self.ctx.timestamp_mask != 0 {
            unsafe {
                self.ctx.device.cmd_write_timestamp2(
                    cmd,
                    vk::PipelineStageFlags2::ALL_COMMANDS,
                    self.pool,
                    index * 2,
                )
            };
        }
        self.open = Some(index);
    }

    /// Closes the open scope with a bottom-of-pass timestamp.
    pub fn end(&mut self, cmd: vk::CommandBuffer) {
        let index = self.open.take().expect("a pass scope is open");
        if self.ctx.timestamp_mask != 0 {
            unsafe {
                self.ctx.device.cmd_write_timestamp2(
                    cmd,
                    vk::PipelineStageFlags2::ALL_COMMANDS,
                    self.pool,
                    index * 2 + 1,
                )
            };
        }
        self.ctx.end_label(cmd);
    }

    /// Times of every scope, after the submission that recorded them has completed (scopes of one name added
    /// up); resets for the next one.
    pub fn results(&mut self) -> Result<Vec<PassTiming>> {
        let count = self.names.len() as u32 * 2;
        let mut ticks = vec![0u64; count as usize];
        let mask = self.ctx.timestamp_mask;
        if mask != 0 && count > 0 {
            unsafe {
                self.ctx.device.get_query_pool_results(
                    self.pool,
                    0,
                    &mut ticks,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )?;
                self.ctx
                    .device
                    .reset_query_pool(self.pool, 0, self.capacity);
            }
        }
        let period_ns = self.ctx.limits.timestamp_period as f64;
        // Scopes of the same name (a pass run once per photon batch) are added up, in order of first use.
        let mut timings: Vec<PassTiming> = Vec::new();
        for (i, pass) in self.names.drain(..).enumerate() {
            let (start, end) = (ticks[2 * i] & mask, ticks[2 * i + 1] & mask);
            // Masked counters may wrap once within a frame.
            let delta = end.wrapping_sub(start) & mask;
            let ms = (mask != 0).then_some(delta as f64 * period_ns * 1e-6);
            match timings.iter_mut().find(|t| t.pass == pass) {
                Some(t) => t.ms = t.ms.zip(ms).map(|(a, b)| a + b),
                None => timings.push(PassTiming { pass, ms }),
            }
        }
        Ok(timings)
    }
}

impl Drop for GpuTimer {
    fn drop(&mut self) {
        unsafe { self.ctx.device.destroy_query_pool(self.pool, None) };
    }
}
