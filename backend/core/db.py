"""The database: one engine per app, sessions, and the Alembic upgrade that creates the schema.

SQLite gets WAL mode and a busy timeout so the run manager's writes and the API's reads do not block
each other, and ``synchronous=NORMAL`` is not used: a kill -9 must never lose a committed row.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import event
from sqlalchemy.engine import Engine
from sqlmodel import Session, create_engine

MIGRATIONS = Path(__file__).resolve().parents[1] / "migrations"


class DatabaseMissing(RuntimeError):
    """The SQLite file that held this server's data is gone; a new empty one is never made in its place."""


def sqlite_path(url: str) -> Path | None:
    if not url.startswith("sqlite"):
        return None
    path = url.split("///", 1)[-1]
    return Path(path) if path and path != ":memory:" else None


def make_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        path = sqlite_path(url)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            existed = {"yes": path.exists()}

            def connect() -> sqlite3.Connection:
                # once the file exists, a connection never creates it again: a file deleted under a running
                # server is an error the API and the health check report, not a new empty database
                if existed["yes"] and not path.exists():
                    raise sqlite3.OperationalError(f"database file {path} is missing (deleted while the server ran)")
                conn = sqlite3.connect(str(path), timeout=30, check_same_thread=False)
                existed["yes"] = True
                return conn

            engine = create_engine(url, creator=connect)
        else:
            engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})

        @event.listens_for(engine, "connect")
        def _pragmas(conn, _record) -> None:  # type: ignore[no-untyped-def]
            cur = conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True)


def upgrade(engine: Engine) -> None:
    """Bring the schema to the newest Alembic revision (creates it on an empty database)."""
    from alembic import command
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", engine.url.render_as_string(hide_password=False))
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "head")


@contextmanager
def session_scope(engine: Engine) -> Iterator[Session]:
    """A session that commits on success and rolls back on any error (nothing half-written)."""
    with Session(engine, expire_on_commit=False) as s:
        try:
            yield s
            s.commit()
        except BaseException:
            s.rollback()
            raise


def check_not_replaced(url: str, data_dir: Path) -> None:
    """Refuse to start on a missing SQLite file that held data before (``<data_dir>/database.json`` names it);
    note the file once it exists. Deleting the marker is how an operator asks for a new empty database."""
    path = sqlite_path(url)
    if path is None:
        return
    marker = data_dir / "database.json"
    known = None
    if marker.is_file():
        try:
            known = json.loads(marker.read_text()).get("sqlite")
        except (OSError, ValueError, AttributeError):
            known = None
    if known == str(path.resolve()) and not path.exists():
        raise DatabaseMissing(
            f"the database file {path} is missing, and it held this server's missions and runs; restore it "
            f"(and its -wal file), or delete {marker} to start with a new empty database"
        )


def note_database(url: str, data_dir: Path) -> None:
    path = sqlite_path(url)
    if path is not None and path.exists():
        (data_dir / "database.json").write_text(json.dumps({"sqlite": str(path.resolve())}) + "\n")
