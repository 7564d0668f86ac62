//! gcz-codec (placeholder; being written).
