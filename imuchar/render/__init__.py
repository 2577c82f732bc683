"""Results to text and documents: tables, JSON, CSV, Kalibr YAML (no files written here)."""
