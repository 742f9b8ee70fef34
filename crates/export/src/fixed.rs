//! Fixed-point cascades in the CMSIS-DSP layout (being written).
