//! Test support shared by the integration tests of lcdepth-dff.

use lcdepth_dff::{Channels, Frame, FrameSource, MemoryStack};

/// The frames of a [`MemoryStack`] without their 8-bit form, so that the solver takes the
/// float path.
pub struct FloatOnly(pub MemoryStack);

impl FrameSource for FloatOnly {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn size(&self) -> (usize, usize) {
        self.0.size()
    }
    fn channels(&self) -> Channels {
        self.0.channels()
    }
    fn load(&self, index: usize) -> Result<Frame, lcdepth_dff::DffError> {
        self.0.load(index)
    }
}
