//! gcz-capi (placeholder; being written).
