"""The paper's experiments as many seeded trials, run on Dask (what `dcl-gcs sweep` runs).

A room of its own beside the domain: it may import the domain (`dcl_gcs`, not `dcl_gcs.app`),
numpy, scipy, dask/distributed, matplotlib and tqdm, and nothing of bridges/, logs/ or api/
(tests/dcl_gcs/test_domain_imports.py checks it). Dask and matplotlib are imported lazily.

plan           which points (scenario family, gains) and seeds each figure needs (pure)
rows           the typed rows of the tables (ResultRow, PositionRow, BoundRow)
work           one task: a batch of trials of one point and one method, run vectorised
runner         Dask: a LocalCluster or a running scheduler, tasks, a progress bar
table          the results tables (CSV), sorted so the same seeds give the same bytes
stats          median and interquartile range per point: what figures draw and the report quotes
figures        one PNG per experiment, median line and interquartile band
report         REPORT.md: each claim of the paper, supported or not, with the numbers
formation_plot the paper's Fig. 5: truth beside each method's aligned estimate (also `simulate`)
pipeline       the whole sweep: plan -> tasks -> tables -> figures -> report
"""

from dcl_gcs.errors import DclError


class SweepError(DclError):
    """A sweep cannot run: the Dask scheduler is unreachable or a task failed."""
