# The lab in one container: open http://localhost:8000/ (API docs at /docs).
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
    restart: unless-stopped
