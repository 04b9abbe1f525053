"""Initial schema: missions, runs, checkpoint events, interventions, run events.

Revision ID: 0001
Revises:
Create Date: 2026-12-13
"""

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def _ts(name: str, nullable: bool) -> sa.Column:
    return sa.Column(name, sa.DateTime(timezone=True), nullable=nullable)


def upgrade() -> None:
    op.create_table(
        "mission",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("description", sa.String, nullable=False),
        sa.Column("filename", sa.String(255), nullable=False),
        sa.Column("format", sa.String(32), nullable=False),
        sa.Column("sha256", sa.String(64), nullable=False, index=True),
        sa.Column("original", sa.LargeBinary, nullable=False),
        sa.Column("checkpoints", sa.JSON, nullable=False),
        sa.Column("points", sa.Integer, nullable=False),
        sa.Column("radius_m", sa.Float, nullable=False),
        sa.Column("rules", sa.String, nullable=False),
        sa.Column("time_limit_s", sa.Float, nullable=True),
        sa.Column("scenario", sa.String, nullable=True),
        _ts("created_at", False),
        _ts("deleted_at", True),
    )
    op.create_table(
        "run",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("mission_id", sa.Integer, sa.ForeignKey("mission.id"), nullable=False, index=True),
        sa.Column("rover", sa.String(32), nullable=False, index=True),
        sa.Column("rover_url", sa.String, nullable=True),
        sa.Column("strategy", sa.String, nullable=False),
        sa.Column("control", sa.String, nullable=False),
        sa.Column("perception", sa.String, nullable=False),
        sa.Column("status", sa.String(16), nullable=False, index=True),
        sa.Column("reason", sa.String, nullable=False),
        _ts("created_at", False),
        _ts("started_at", True),
        _ts("ended_at", True),
        sa.Column("elapsed_s", sa.Float, nullable=False),
        sa.Column("checkpoints_total", sa.Integer, nullable=False),
        sa.Column("checkpoints_reached", sa.Integer, nullable=False),
        sa.Column("flipped", sa.Boolean, nullable=False),
        sa.Column("score", sa.JSON, nullable=True),
        sa.Column("recording_path", sa.String, nullable=True),
        sa.Column("record_path", sa.String, nullable=True),
        sa.Column("trajectory", sa.JSON, nullable=True),
    )
    op.create_table(
        "checkpointevent",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("run_id", sa.Integer, sa.ForeignKey("run.id"), nullable=False, index=True),
        sa.Column("sequence", sa.Integer, nullable=False),
        sa.Column("mission_time_s", sa.Float, nullable=False),
        _ts("reached_at", False),
    )
    op.create_table(
        "intervention",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("run_id", sa.Integer, sa.ForeignKey("run.id"), nullable=False, index=True),
        _ts("started_at", False),
        _ts("ended_at", True),
        sa.Column("reason", sa.String(500), nullable=False),
        sa.Column("who", sa.String(100), nullable=False),
        sa.Column("note", sa.String(500), nullable=False),
        sa.Column("requested_by_robot", sa.Boolean, nullable=False),
    )
    op.create_table(
        "runevent",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("run_id", sa.Integer, sa.ForeignKey("run.id"), nullable=False, index=True),
        sa.Column("t", sa.Float, nullable=False),
        _ts("at", False),
        sa.Column("kind", sa.String(64), nullable=False),
        sa.Column("data", sa.JSON, nullable=False),
    )


def downgrade() -> None:
    for name in ("runevent", "intervention", "checkpointevent", "run", "mission"):
        op.drop_table(name)
