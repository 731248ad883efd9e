"""What to build: bridge designs (the report's offsets; the analysis and optimizer come later)."""
