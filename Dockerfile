# dcl-gcs service image:
#   docker build -t dcl-gcs .
#   docker run -e DCL_GCS_TOKEN=$(openssl rand -hex 16) -p 8000:8000 -p 14550:14550/udp dcl-gcs
# HTTP listens on 0.0.0.0 here, so reads need the bearer token too (the service refuses to
# start without one); DCL_GCS_OPEN_READS=1 serves reads to anyone who reaches the port
# instead. Host names other than localhost: DCL_GCS_ALLOWED_HOSTS=gcs.lan,10.0.0.5.
# MAVLink signing: mount the 32-byte key and set DCL_GCS_SIGNING_KEY_FILE=/data/swarm.key.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
RUN useradd --create-home --uid 10001 gcs
WORKDIR /app
COPY pyproject.toml README.md ./
COPY dcl_gcs ./dcl_gcs
COPY bridges ./bridges
COPY logs ./logs
COPY api ./api
COPY experiments ./experiments
RUN pip install --no-cache-dir . && mkdir -p /data/recordings && chown -R gcs /data

USER gcs
WORKDIR /data
# HTTP API and live page; MAVLink from the vehicles (UDP)
EXPOSE 8000 14550/udp
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD python -c "import os, sys, urllib.request as u; t = os.environ.get('DCL_GCS_TOKEN'); r = u.Request('http://127.0.0.1:8000/api/v1/health', headers={'Authorization': 'Bearer ' + t} if t else {}); sys.exit(0 if u.urlopen(r, timeout=2).status == 200 else 1)"
CMD ["dcl-gcs", "serve", "--host", "0.0.0.0", "--port", "8000", "--link", "udpin:0.0.0.0:14550", "--record-dir", "/data/recordings"]
