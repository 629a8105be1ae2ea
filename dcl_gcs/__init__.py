"""dcl-gcs: distributed range-only localization of UGV/UAV swarms (the domain).

Pure numpy/scipy. The composition root (`dcl_gcs.app`) wires it to MAVLink (`bridges`),
MCAP (`logs`) and the HTTP API (`api`).
"""

__version__ = "0.1.0"
