//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::sync::{Arc, OnceLock};

use jostle::gpu::GpuContext;

/// The one GPU context of this test process. GPU tests never skip: with no
/// adapter they fail, saying how to install one (CI installs lavapipe).
pub fn gpu() -> Arc<GpuContext> {
    static CTX: OnceLock<Arc<GpuContext>> = OnceLock::new();
    CTX.get_or_init(|| match GpuContext::new() {
        Ok(ctx) => Arc::new(ctx),
        Err(e) => panic!(
            "GPU tests need a wgpu adapter and found none ({e}). \
             Run scripts/setup.sh, which installs Mesa's lavapipe Vulkan driver."
        ),
    })
    .clone()
}
