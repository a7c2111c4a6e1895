"""Persistence: SQLModel tables (``models``), the engine and sessions (``engine``), and the
Alembic glue (``migrate``). Migrations under ``alembic/`` are the only way the schema changes."""
