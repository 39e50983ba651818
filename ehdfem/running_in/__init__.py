"""Running-in: load cycles, Archard wear and profile updates until contact fades.

==================  ============================================================
module              responsibility
==================  ============================================================
``loop``            the operating programme and the running-in generator
``checkpoint``      the state after every step on disk, its fingerprint, file names
``summary``         the worn zone, why a run stopped, the per-step history
==================  ============================================================
"""

from .loop import (
    Criteria,
    OperatingPoint,
    RunningInRecord,
    RunningInResult,
    WarmState,
    checkpoint_warm_state,
    load_profile,
    rig_programme,
    run_running_in,
    running_in,
    save_profile,
)
from .summary import WORN_ZONE_THRESHOLD, filtered_max, stopped_by, summarize, worn_zone

__all__ = [
    "WORN_ZONE_THRESHOLD",
    "Criteria",
    "OperatingPoint",
    "RunningInRecord",
    "RunningInResult",
    "WarmState",
    "checkpoint_warm_state",
    "filtered_max",
    "load_profile",
    "rig_programme",
    "run_running_in",
    "running_in",
    "save_profile",
    "stopped_by",
    "summarize",
    "worn_zone",
]
