# Swarm Lab: the REST API (8000) and the viewer (8080, also relayed on 8000); also the image of the
# Dask scheduler and workers in docker-compose.yml (`dask` is in the same venv).
# The same steps as `make run`: a venv, the project installed into it, `swarmlab serve`.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    SWARMLAB_HOST=0.0.0.0 \
    SWARMLAB_API_PORT=8000 \
    SWARMLAB_VIEWER_PORT=8080 \
    SWARMLAB_DATA_DIR=/srv/swarmlab/data

RUN useradd --create-home --uid 10001 lab
WORKDIR /srv/swarmlab
COPY pyproject.toml README.md ./
COPY app ./app
COPY presets ./presets
COPY sweeps ./sweeps
RUN python -m venv .venv && .venv/bin/pip install --quiet -e . && mkdir -p data && chown -R lab:lab /srv/swarmlab

USER lab
EXPOSE 8000 8080
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
  CMD ["/srv/swarmlab/.venv/bin/python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status != 200)"]
CMD ["/srv/swarmlab/.venv/bin/swarmlab", "serve", "--preset", "aggregation-strategy-4", "--speed", "20"]
