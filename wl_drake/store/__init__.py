"""Files and persistence: output folders written whole with their manifest, typed CSV tables, a run's
folder (:mod:`.runs`: ``result.npz``, ``log.csv``, the manifest of ``metrics.json``), a working shift's
files (:mod:`.shift_files`: ``cycles.csv``, ``paths.csv``, the names of its files)."""

from wl_drake.lazy import lazy_exports

# Each name is imported from its module when first read (wl_drake/lazy.py): importing the package
# costs nothing, and a command loads only what it uses.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "wl_drake.store.outputs": (
            "MANIFEST_NAME",
            "OutputDir",
            "check_file_target",
            "check_folder_target",
            "deferred_interrupts",
            "drake_version",
            "read_manifest",
            "staged_file",
            "write_text_atomic",
        ),
        "wl_drake.store.runs": (
            "LOG_COLUMNS",
            "RUN_FILES",
            "SavedRun",
            "check_run_site",
            "load_result",
            "load_run",
            "manifest",
            "save_result",
            "write_log_csv",
        ),
        "wl_drake.store.shift_files": (
            "CYCLES_NAME",
            "PATHS_NAME",
            "SHIFT_KIND",
            "STATE_NAME",
            "SUMMARY_NAME",
            "check_shift_folder",
            "read_paths",
        ),
        "wl_drake.store.typed_csv": ("CsvSchema", "TableWriter"),
    },
)

__all__ = [
    "CYCLES_NAME",
    "LOG_COLUMNS",
    "MANIFEST_NAME",
    "PATHS_NAME",
    "RUN_FILES",
    "SHIFT_KIND",
    "STATE_NAME",
    "SUMMARY_NAME",
    "CsvSchema",
    "OutputDir",
    "SavedRun",
    "TableWriter",
    "check_file_target",
    "check_folder_target",
    "check_run_site",
    "check_shift_folder",
    "deferred_interrupts",
    "drake_version",
    "load_result",
    "load_run",
    "manifest",
    "read_manifest",
    "read_paths",
    "save_result",
    "shift_files",
    "staged_file",
    "write_log_csv",
    "write_text_atomic",
]
