//! gcz-traverse (placeholder; being written).
