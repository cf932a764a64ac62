"""Campaigns: many seeded runs from one spec, on a local process pool or Ray, resumable, summarised
with confidence intervals (``trctl campaign``).

- ``spec``: ``load_spec`` / ``expand`` a TOML spec into normalised ``RunSpec`` s (run ids);
- ``runner``: ``run_campaign`` (backends, the output folder, resume), ``execute_run`` (one run);
- ``stats``: ``summarize_campaign`` (the Fig. 12 table with 95 % CIs, paired off / on tests).
"""

from .runner import BACKENDS, CampaignResult, execute_run, read_index, run_campaign, run_metrics, write_index
from .spec import PLAN_SOURCES, PlanSource, RunSpec, SpecError, expand, load_spec, run_id
from .stats import format_summary, summarize_campaign

__all__ = [
    "BACKENDS",
    "CampaignResult",
    "PLAN_SOURCES",
    "PlanSource",
    "RunSpec",
    "SpecError",
    "execute_run",
    "expand",
    "format_summary",
    "load_spec",
    "read_index",
    "run_campaign",
    "run_id",
    "run_metrics",
    "summarize_campaign",
    "write_index",
]
