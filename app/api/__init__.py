"""The REST API (FastAPI under /api/v1) over the live sessions."""
