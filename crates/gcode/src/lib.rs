//! gcz-gcode (placeholder; being written).
