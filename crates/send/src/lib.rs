//! gcz-send (placeholder; being written).
