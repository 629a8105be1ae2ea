"""The dcl-gcs MAVLink dialect: `dcl.xml` (includes common.xml) and its generated module."""
