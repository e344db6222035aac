# The lab in one container: open http://localhost:8000/ (API docs at /docs).
# Sweeps go to the Dask cluster beside it (a scheduler and two workers from the same image);
# `docker compose up --scale worker=N` adds workers. The sweep store lives in the swarmlab-data volume.
services:
  lab:
    build: .
    image: swarmlab:latest
    ports:
      - "8000:8000"   # API, docs and the viewer pages
      - "8080:8080"   # the viewer pages alone
    environment:
      SWARMLAB_MAX_SESSIONS: "8"
      SWARMLAB_MAX_ROBOTS_PER_SESSION: "2000"
      SWARMLAB_SWEEP_BACKEND: "dask"
      SWARMLAB_DASK_SCHEDULER: "tcp://scheduler:8786"
      SWARMLAB_DATA_DIR: "/srv/swarmlab/data"
    volumes:
      - swarmlab-data:/srv/swarmlab/data
    depends_on:
      - scheduler
    restart: unless-stopped
  scheduler:
    image: swarmlab:latest
    command: ["/srv/swarmlab/.venv/bin/dask", "scheduler", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787"]
    ports:
      - "8787:8787"   # the Dask dashboard
    healthcheck:
      disable: true
    restart: unless-stopped
  worker:
    image: swarmlab:latest
    command: ["/srv/swarmlab/.venv/bin/dask", "worker", "tcp://scheduler:8786", "--nworkers", "auto",
              "--nthreads", "1"]
    depends_on:
      - scheduler
    deploy:
      replicas: 2
    healthcheck:
      disable: true
    restart: unless-stopped

volumes:
  swarmlab-data:
