"""Files in and out: measured logs, atomic writes (a killed run never leaves a truncated file)."""

from .atomic import (
    RUN_FILE,
    atomic_write_bytes,
    atomic_write_text,
    check_output_folder,
    staged_directory,
)
from .logs import Log, load_log

__all__ = [
    "RUN_FILE",
    "Log",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_folder",
    "load_log",
    "staged_directory",
]
