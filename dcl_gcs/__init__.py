"""dcl-gcs: distributed range-only localization of UGV/UAV swarms (the domain).

Pure numpy/scipy (and qdldl, a sparse LDL^T, for central from 1,000 robots). The
composition root (`dcl_gcs.app`) wires it to MAVLink (`bridges`), MCAP (`logs`) and the
HTTP API (`api`).
"""

__version__ = "0.1.0"
