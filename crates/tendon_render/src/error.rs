//! Why a frame could not be made, and wgpu's errors as one line.

/// Why a frame could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter (no GPU and no software Vulkan driver).
    #[error(
        "no graphics adapter: {0} (on a machine without a GPU, install Mesa's software Vulkan driver: mesa-vulkan-drivers libvulkan1)"
    )]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the graphics device could not be created: {0}")]
    Device(String),
    /// No window could be opened (no display, or the adapter cannot present to it).
    #[error("no window: {0}")]
    Window(String),
    /// A size of zero or over the adapter's limit.
    #[error("frame size {0}x{1} is not supported (1 to {2} pixels a side)")]
    Size(u32, u32, u32),
    /// The device refused work: out of memory, or a call it found invalid.
    #[error("the graphics device failed: {0}")]
    Gpu(String),
}

/// A wgpu error as one line: its message, without the multi-line source chain.
pub(crate) fn gpu_message(e: &wgpu::Error) -> String {
    let text = e.to_string();
    let line = text
        .lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("unknown error");
    line.trim().to_owned()
}
