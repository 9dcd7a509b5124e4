"""The cornerlab web service (SPEC §7): FastAPI, SQLAlchemy + alembic, background jobs.

Only this package imports fastapi, starlette, sqlalchemy, alembic and uvicorn; the physics
packages never do.
"""
