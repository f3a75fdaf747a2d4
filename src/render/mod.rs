//! Headless wgpu harness: draws compiled materials offscreen and reads the pixels back.
