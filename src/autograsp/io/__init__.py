"""Disk I/O: recordings in the docs/design.md section 3 layout, depth PNGs, camera.json, Parquet tables."""
