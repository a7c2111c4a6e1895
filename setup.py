"""The one part of the build that pyproject.toml cannot declare: which packages go in.

Every package under server/ (found, so a new one needs no entry here), plus the top-level
alembic/ folder installed as ``server.db.migrations``: alembic/ is where migrations are
written and reviewed, but a wheel installs only packages, and ``sidewalk db upgrade`` needs
the scripts wherever Sidewalk is installed (server/db/migrate.py looks in both places).
pyproject.toml's ``packages.find`` cannot add a package from outside its folder, hence this.
The dashboard's build, server/web_dist/ (no Python in it), goes in as namespace packages, so
that its files are package data; their patterns are in pyproject.toml.
"""

from setuptools import find_namespace_packages, find_packages, setup

MIGRATIONS = "server.db.migrations"

setup(
    packages=[
        *find_packages(include=["server", "server.*"]),
        *find_namespace_packages(include=["server.web_dist", "server.web_dist.*"]),
        MIGRATIONS,
        f"{MIGRATIONS}.versions",
    ],
    package_dir={MIGRATIONS: "alembic"},
)
