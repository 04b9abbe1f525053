"""Mission control on a real PostgreSQL server (Debian's ``postgresql`` package), and the migrations against
the models on both databases.

The server is started per module with initdb + pg_ctl in a temp folder (as the ``postgres`` user when we are
root: initdb refuses root), trust auth, listening on 127.0.0.1 and a free port; each test gets a fresh
``genie`` database. Without the server binaries the Postgres tests are skipped, saying how to install them.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import Column, Integer, MetaData, inspect, text
from sqlmodel import SQLModel

import backend.models  # noqa: F401  (the tables on SQLModel.metadata)
from backend.core.db import make_engine, upgrade
from tests.server.conftest import serve, settings_for
from tests.server.procs import REPO, Postgres, postgres_unavailable, start_postgres, wait_for

TABLES = {"mission", "run", "checkpointevent", "intervention", "runevent"}


@pytest.fixture(scope="module")
def postgres_server() -> Iterator[Postgres]:
    why = postgres_unavailable()
    if why is not None:
        pytest.skip(why)
    pg = start_postgres()
    try:
        yield pg
    finally:
        pg.stop()


@pytest.fixture
def pg_url(postgres_server: Postgres) -> Iterator[str]:
    """``postgresql+psycopg://postgres@127.0.0.1:PORT/genie``, an empty database for this test."""
    postgres_server.sql("DROP DATABASE IF EXISTS genie WITH (FORCE)")
    postgres_server.sql("CREATE DATABASE genie")
    yield postgres_server.url("genie")


def _head() -> str:
    from alembic.config import Config
    from alembic.script import ScriptDirectory

    from backend.core.db import MIGRATIONS

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    head = ScriptDirectory.from_config(cfg).get_current_head()
    assert head is not None
    return head


def test_migration_creates_the_schema_on_postgres(pg_url):
    engine = make_engine(pg_url)
    try:
        assert not TABLES & set(inspect(engine).get_table_names())
        upgrade(engine)
        upgrade(engine)  # a second start changes nothing
        insp = inspect(engine)
        assert TABLES | {"alembic_version"} <= set(insp.get_table_names())
        with engine.connect() as c:
            assert c.execute(text("SELECT version_num FROM alembic_version")).scalars().all() == [_head()]
            assert c.execute(text("SELECT current_setting('server_version_num')::int")).scalar() >= 120000
        run_cols = {c["name"]: c for c in insp.get_columns("run")}
        assert str(run_cols["score"]["type"]) == "JSON"
        assert run_cols["started_at"]["type"].timezone is True
        assert run_cols["mission_id"]["nullable"] is False
        fks = insp.get_foreign_keys("runevent")
        assert [(f["referred_table"], f["constrained_columns"]) for f in fks] == [("run", ["run_id"])]
        assert "ix_run_status" in {i["name"] for i in insp.get_indexes("run")}
    finally:
        engine.dispose()


@pytest.mark.parametrize("db", ["sqlite", "postgresql"])
def test_migrations_match_the_models(db, tmp_path, request):
    """Alembic's autogenerate comparison of the migrated database with the SQLModel tables finds nothing:
    a model change without a migration (or the reverse) fails here."""
    url = f"sqlite:///{tmp_path / 'genie.db'}" if db == "sqlite" else request.getfixturevalue("pg_url")
    engine = make_engine(url)
    try:
        upgrade(engine)
        with engine.connect() as c:
            mc = MigrationContext.configure(c, opts={"compare_type": True, "compare_server_default": True})
            diff = compare_metadata(mc, SQLModel.metadata)
        assert diff == [], "\n".join(map(str, diff))
        assert set(SQLModel.metadata.tables) >= TABLES
        # the comparison is not blind: a column the migrations lack shows up
        changed = MetaData()
        for t in SQLModel.metadata.tables.values():
            t.to_metadata(changed)
        changed.tables["run"].append_column(Column("not_migrated", Integer, nullable=True))
        with engine.connect() as c:
            diff = compare_metadata(MigrationContext.configure(c, opts={"compare_type": True}), changed)
        assert [(d[0], d[3].name) for d in diff if isinstance(d, tuple)] == [("add_column", "not_migrated")]
    finally:
        engine.dispose()


@pytest.mark.slow
def test_app_on_postgres_run_intervention_score_and_restart(pg_url, tmp_path: Path):
    """The whole API on Postgres: upload, a short run on the built-in simulator, an intervention, stop, the
    score stored; then a second app on the same database (a restart) shows all of it unchanged."""
    raw = (REPO / "missions" / "examples" / "campus_loop.yaml").read_bytes()
    settings = settings_for(tmp_path / "data", database_url=pg_url)
    with serve(settings) as live:
        health = live.get("/api/health").json()
        assert health["database"] == "postgresql"
        r = live.post("/api/missions", files={"file": ("campus_loop.yaml", raw)})
        assert r.status_code == 201, r.text
        mission = r.json()
        r = live.post("/api/runs", json={"mission_id": mission["id"], "rover": "sim"})
        assert r.status_code == 201, r.text
        run_id = r.json()["id"]
        live.wait_run(run_id, lambda x: x["status"] == "running", 60, "running")
        r = live.post(f"/api/runs/{run_id}/interventions", json={"reason": "check", "who": "pg"})
        assert r.status_code == 201, r.text
        live.wait_run(run_id, lambda x: x["intervention_active"] and x["status"] == "paused", 20, "paused")
        r = live.post(f"/api/runs/{run_id}/interventions/end", json={"note": "ok"})
        assert r.status_code == 200, r.text
        live.wait_run(run_id, lambda x: x["status"] == "running", 20, "running again")
        r = live.post(f"/api/runs/{run_id}/stop")
        assert r.status_code == 200, r.text
        stopped = r.json()
        assert stopped["status"] == "stopped" and stopped["ended_at"] is not None
        wait_for(lambda: live.get(f"/api/runs/{run_id}/events", params={"kind": "run_finished"}).json(), 20, "finish")
        before = {
            "run": live.get(f"/api/runs/{run_id}").json(),
            "events": live.get(f"/api/runs/{run_id}/events").json(),
            "interventions": live.get(f"/api/runs/{run_id}/interventions").json(),
            "score": live.get(f"/api/runs/{run_id}/score").json(),
            "mission": live.get(f"/api/missions/{mission['id']}").json(),
        }
    assert before["run"]["score"] is not None and before["run"]["score"]["interventions"] == 1
    assert before["score"]["interventions"] == 1 and before["score"]["penalty"] > 0
    kinds = [e["kind"] for e in before["events"]]
    assert {"run_start", "intervention_start", "intervention_end", "run_finished"} <= set(kinds), kinds
    assert len(before["interventions"]) == 1 and before["interventions"][0]["ended_at"] is not None

    with serve(settings_for(tmp_path / "data", database_url=pg_url), start_simulator=False) as live:
        after = {
            "run": live.get(f"/api/runs/{run_id}").json(),
            "events": live.get(f"/api/runs/{run_id}/events").json(),
            "interventions": live.get(f"/api/runs/{run_id}/interventions").json(),
            "score": live.get(f"/api/runs/{run_id}/score").json(),
            "mission": live.get(f"/api/missions/{mission['id']}").json(),
        }
        assert after == before
        assert live.get(f"/api/missions/{mission['id']}/file").content == raw
        assert [m["id"] for m in live.get("/api/missions").json()] == [mission["id"]]
