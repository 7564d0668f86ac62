//! gcz-paths (placeholder; being written).
