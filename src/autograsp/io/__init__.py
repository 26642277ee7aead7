"""Disk I/O: recordings in the DESIGN.md section 3 layout, depth PNGs, camera.json, Parquet tables."""
