//! gcz-entropy (placeholder; being written).
