//! gcz-planner (placeholder; being written).
