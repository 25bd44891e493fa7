"""Readers and writers of the FORMATS.md contracts. Only this package touches files."""

from probdet.io.atomic import atomic_write_bytes, atomic_write_text
from probdet.io.camera_file import load_camera, save_camera
from probdet.io.tables import read_csv_table, write_csv_rows
from probdet.io.yamlio import load_yaml

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "load_camera",
    "save_camera",
    "read_csv_table",
    "write_csv_rows",
    "load_yaml",
]
