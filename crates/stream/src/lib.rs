//! gcz-stream (placeholder; being written).
