# dcl-gcs service image: `docker build -t dcl-gcs . && docker run -p 8000:8000 -p 14550:14550/udp dcl-gcs`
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
  CMD python -c "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=2).status == 200 else 1)"
CMD ["dcl-gcs", "serve", "--host", "0.0.0.0", "--port", "8000", "--link", "udpin:0.0.0.0:14550", "--record-dir", "/data/recordings"]
