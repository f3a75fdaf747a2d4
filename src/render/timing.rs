//! GPU time of a draw, from render-pass timestamp queries.

use super::draw::{DrawSpec, prepare};
use super::target::map_read;
use super::{Gpu, RenderError};

/// Renders `spec` `frames` times (one submission each, same pipeline and resources) and returns
/// each frame's GPU duration in nanoseconds, from the render pass's beginning and end
/// timestamps scaled by `Queue::get_timestamp_period`.
///
/// Errors with [`RenderError::NoTimestamps`] when the device has no `TIMESTAMP_QUERY`.
/// Software rasterizers give real but noisy durations: report medians, never thresholds.
pub fn time_draws(gpu: &Gpu, spec: &DrawSpec, frames: u32) -> Result<Vec<f64>, RenderError> {
    if !gpu.timestamps {
        return Err(RenderError::NoTimestamps(gpu.adapter_info.name.clone()));
    }
    let max_frames = wgpu::QUERY_SET_MAX_QUERIES / 2;
    if frames == 0 || frames > max_frames {
        return Err(RenderError::InvalidSpec(format!(
            "time_draws needs 1..={max_frames} frames, got {frames}"
        )));
    }
    let query_count = 2 * frames;
    let bytes = u64::from(query_count) * u64::from(wgpu::QUERY_SIZE);
    let (prepared, queries, resolved, readback) = gpu.capture(|| {
        let prepared = prepare(gpu, spec)?;
        let queries = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("relief draw timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: query_count,
        });
        let resolved = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("relief resolved timestamps"),
            size: bytes,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("relief timestamp readback"),
            size: bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Ok((prepared, queries, resolved, readback))
    })?;

    let ticks = gpu.capture(|| {
        for frame in 0..frames {
            let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("relief timed draw"),
            });
            prepared.encode_pass(
                &mut encoder,
                spec.clear,
                Some(wgpu::RenderPassTimestampWrites {
                    query_set: &queries,
                    beginning_of_pass_write_index: Some(2 * frame),
                    end_of_pass_write_index: Some(2 * frame + 1),
                }),
            );
            if frame + 1 == frames {
                encoder.resolve_query_set(&queries, 0..query_count, &resolved, 0);
                encoder.copy_buffer_to_buffer(&resolved, 0, &readback, 0, bytes);
            }
            gpu.queue.submit([encoder.finish()]);
        }
        map_read(gpu, &readback)
    })?;

    let period_ns = f64::from(gpu.queue.get_timestamp_period());
    let ticks: Vec<u64> = ticks
        .chunks_exact(8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
        .collect();
    Ok(ticks
        .chunks_exact(2)
        .map(|pair| pair[1].wrapping_sub(pair[0]) as f64 * period_ns)
        .collect())
}

/// The median (mean of the middle two for an even count); NaN for an empty slice.
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let middle = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[middle]
    } else {
        (sorted[middle - 1] + sorted[middle]) / 2.0
    }
}
