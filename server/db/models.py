"""SQLModel tables: datasets, bags, situation labels, scenarios, planner configs and scores."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, Literal, get_args

from sqlalchemy import JSON, BigInteger, Column, Index, LargeBinary, UniqueConstraint
from sqlmodel import Field, SQLModel


def _now() -> datetime:
    return datetime.now(UTC)


class Dataset(SQLModel, table=True):
    """A named collection of ingested bags (e.g. ``demo-campus``, ``scand``)."""

    id: int | None = Field(default=None, primary_key=True)
    name: str = Field(index=True, unique=True)
    created_at: datetime = Field(default_factory=_now)


class Bag(SQLModel, table=True):
    """One ingested ROS1 bag; its arrays live in ``arrays_dir`` (relative to SIDEWALK_HOME)."""

    __table_args__ = (UniqueConstraint("dataset_id", "sha256", "params_hash"),)

    id: int | None = Field(default=None, primary_key=True)
    dataset_id: int = Field(foreign_key="dataset.id", index=True, ondelete="CASCADE")
    file_name: str
    source_path: str
    sha256: str = Field(index=True)
    size_bytes: int = Field(sa_column=Column(BigInteger, nullable=False))
    robot: str  # "jackal" | "spot"
    has_lidar: bool
    synthetic: bool
    duration_s: float
    # First odometry stamp; every "t" in Sidewalk is seconds since this.
    t0_ns: int = Field(sa_column=Column(BigInteger, nullable=False))
    n_odom: int
    n_scans: int
    arrays_dir: str
    params_hash: str
    ingest_params: dict[str, Any] = Field(sa_column=Column(JSON, nullable=False))
    tags: list[str] = Field(default_factory=list, sa_column=Column(JSON, nullable=False))
    warnings: list[str] = Field(default_factory=list, sa_column=Column(JSON, nullable=False))
    # Scenario parameters are part of ingest_params too; kept as columns for queries.
    history_s: float
    goal_distance_m: float
    stride_s: float
    created_at: datetime = Field(default_factory=_now)


class BagLabel(SQLModel, table=True):
    """A labelled time range of a bag (situation in progress), from the sidecar CSV."""

    id: int | None = Field(default=None, primary_key=True)
    bag_id: int = Field(foreign_key="bag.id", index=True, ondelete="CASCADE")
    label: str
    t_start_s: float
    t_end_s: float


class Scenario(SQLModel, table=True):
    """S_t: the 2 s of observations before t, the 10 m goal and the demonstration (by index)."""

    __table_args__ = (UniqueConstraint("bag_id", "k"),)

    id: int | None = Field(default=None, primary_key=True)
    bag_id: int = Field(foreign_key="bag.id", index=True, ondelete="CASCADE")
    k: int  # ordinal within the bag
    t_s: float  # seconds since the bag's first odometry stamp
    t_ns: int = Field(sa_column=Column(BigInteger, nullable=False))  # odometry stamp of P_t
    odom_index: int  # index of P_t in the bag's odometry arrays
    goal_index: int  # index of P_tg (the demonstration is odom_index..goal_index inclusive)
    x_odom: float
    y_odom: float
    yaw_odom: float
    goal_x_odom: float
    goal_y_odom: float
    goal_x_robot: float
    goal_y_robot: float
    demo_length_m: float
    labels: list[str] = Field(default_factory=list, sa_column=Column(JSON, nullable=False))


class ScenarioLabel(SQLModel, table=True):
    """Label index for filtering scenarios: a SCAND bag tag or a situation covering t."""

    __table_args__ = (
        UniqueConstraint("scenario_id", "label"),
        Index("ix_scenariolabel_label", "label"),
    )

    id: int | None = Field(default=None, primary_key=True)
    scenario_id: int = Field(foreign_key="scenario.id", index=True, ondelete="CASCADE")
    label: str
    source: str  # "tag" (per bag, SCAND-style) | "situation" (time range, sidecar)


class PlannerConfig(SQLModel, table=True):
    """A planner with one parameterisation; results point here so configs are never lost."""

    __table_args__ = (UniqueConstraint("planner", "config_hash"),)

    id: int | None = Field(default=None, primary_key=True)
    planner: str = Field(index=True)
    config_hash: str
    config: dict[str, Any] = Field(sa_column=Column(JSON, nullable=False))
    created_at: datetime = Field(default_factory=_now)


class Score(SQLModel, table=True):
    """One planner config's result on one scenario."""

    __table_args__ = (UniqueConstraint("scenario_id", "planner_config_id"),)

    id: int | None = Field(default=None, primary_key=True)
    scenario_id: int = Field(foreign_key="scenario.id", index=True, ondelete="CASCADE")
    planner_config_id: int = Field(foreign_key="plannerconfig.id", index=True, ondelete="CASCADE")
    hausdorff: float
    frechet: float | None = None
    ade: float | None = None
    fde: float | None = None
    # The plan's status (server.planners.base.PlanStatus): "failed" scores hausdorff = inf.
    status: str = Field(default="ok", sa_column_kwargs={"server_default": "ok"})
    reason: str = Field(default="", sa_column_kwargs={"server_default": ""})  # "" when ok
    duration_s: float
    n_path: int
    created_at: datetime = Field(default_factory=_now)


class ScorePath(SQLModel, table=True):
    """The planned path a Score was computed from, kept for the review dashboard's layers.

    ``xy_robot`` holds the (N, 2) float64 array (m, robot frame at t) as little-endian bytes
    (``server.eval.stored_paths``): exactly the points the Hausdorff distance was computed on,
    so the pair of points realising it is recovered exactly. A table apart from Score, so the
    aggregate queries over scores never read these blobs.
    """

    __table_args__ = (UniqueConstraint("scenario_id", "planner_config_id"),)

    id: int | None = Field(default=None, primary_key=True)
    scenario_id: int = Field(foreign_key="scenario.id", ondelete="CASCADE")
    planner_config_id: int = Field(foreign_key="plannerconfig.id", index=True, ondelete="CASCADE")
    n_points: int
    xy_robot: bytes = Field(sa_column=Column(LargeBinary, nullable=False))


class LearningSplit(SQLModel, table=True):
    """A by-bag train/val/test split of a dataset, fixed by its seed (never by scenario)."""

    __table_args__ = (UniqueConstraint("dataset_id", "name"),)

    id: int | None = Field(default=None, primary_key=True)
    dataset_id: int = Field(foreign_key="dataset.id", index=True, ondelete="CASCADE")
    name: str  # e.g. "default"
    seed: int
    # {"train": [bag ids], "val": [...], "test": [...]}
    bags: dict[str, list[int]] = Field(sa_column=Column(JSON, nullable=False))
    created_at: datetime = Field(default_factory=_now)


class Checkpoint(SQLModel, table=True):
    """A trained model (bc, classifier or hybrid) and everything needed to trust it."""

    id: int | None = Field(default=None, primary_key=True)
    name: str = Field(index=True, unique=True)
    kind: str = Field(index=True)  # "bc" | "classifier" | "hybrid"
    dataset_id: int = Field(foreign_key="dataset.id", index=True, ondelete="CASCADE")
    split_id: int | None = Field(default=None, foreign_key="learningsplit.id", ondelete="SET NULL")
    path: str  # relative to SIDEWALK_HOME
    config: dict[str, Any] = Field(sa_column=Column(JSON, nullable=False))
    metrics: dict[str, Any] = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))
    code_version: str
    # SHA-256 of the weights and training config (server.learn.checkpoints.content_hash): the
    # checkpoint's identity; learned planners' results are keyed on it, not on the name.
    content_hash: str | None = Field(default=None, index=True)
    # When the current content was trained (retraining under the same name moves it).
    created_at: datetime = Field(default_factory=_now)


class PlaybackRun(SQLModel, table=True):
    """A closed-loop playback of one bag's consecutive scenarios with a switching planner."""

    id: int | None = Field(default=None, primary_key=True)
    bag_id: int = Field(foreign_key="bag.id", index=True, ondelete="CASCADE")
    planner: str
    config: dict[str, Any] = Field(sa_column=Column(JSON, nullable=False))
    created_at: datetime = Field(default_factory=_now)


class PlaybackStep(SQLModel, table=True):
    """Which planner was active at one scenario of a playback, and why."""

    __table_args__ = (UniqueConstraint("run_id", "scenario_id"),)

    id: int | None = Field(default=None, primary_key=True)
    run_id: int = Field(foreign_key="playbackrun.id", index=True, ondelete="CASCADE")
    scenario_id: int = Field(foreign_key="scenario.id", index=True, ondelete="CASCADE")
    t_s: float
    active: str  # planner that produced the path at this step, e.g. "move_base" | "bc"
    p_compliant: float | None = None  # classifier's probability that move_base is compliant
    vote: str | None = None  # the raw (pre-hysteresis) choice
    override: bool = False  # safety override forced the geometric planner
    hausdorff: float | None = None


class ApiToken(SQLModel, table=True):
    """A bearer token of the REST API; only the SHA-256 of the token is stored."""

    id: int | None = Field(default=None, primary_key=True)
    name: str = Field(index=True, unique=True)
    role: str  # "viewer" | "experimenter" | "admin"
    token_hash: str = Field(index=True, unique=True)  # hex SHA-256 of the token
    created_at: datetime = Field(default_factory=_now)
    last_used_at: datetime | None = None
    revoked: bool = False


class WebSession(SQLModel, table=True):
    """A browser's sign-in: a token exchanged once for an HttpOnly cookie (``POST /session``).

    Only the SHA-256 of the cookie's secret is stored; the session acts with its token's role
    and ends with it (revoked token, ``DELETE /session``, or ``expires_at``).
    """

    id: int | None = Field(default=None, primary_key=True)
    token_id: int = Field(foreign_key="apitoken.id", index=True, ondelete="CASCADE")
    session_hash: str = Field(index=True, unique=True)  # hex SHA-256 of the cookie's secret
    created_at: datetime = Field(default_factory=_now)
    expires_at: datetime = Field(index=True)


class Annotation(SQLModel, table=True):
    """A reviewer's label on a scenario, or on a time range of a bag (exactly one target)."""

    id: int | None = Field(default=None, primary_key=True)
    scenario_id: int | None = Field(
        default=None, foreign_key="scenario.id", index=True, ondelete="CASCADE"
    )
    bag_id: int | None = Field(default=None, foreign_key="bag.id", index=True, ondelete="CASCADE")
    t_start_s: float | None = None  # with bag_id: seconds since the bag's first odometry stamp
    t_end_s: float | None = None  # with bag_id; t_end_s >= t_start_s
    tags: list[str] = Field(default_factory=list, sa_column=Column(JSON, nullable=False))
    note: str = ""
    author: str = Field(index=True)  # the name of the token that wrote it
    created_at: datetime = Field(default_factory=_now)
    updated_at: datetime = Field(default_factory=_now)


JobStatus = Literal["queued", "running", "cancelling", "cancelled", "done", "failed"]
JobKind = Literal["evaluate", "ingest"]
JOB_STATES: tuple[str, ...] = get_args(JobStatus)
JOB_FINAL_STATES = frozenset({"cancelled", "done", "failed"})


class Job(SQLModel, table=True):
    """A batch job (evaluate a dataset × planners, or ingest bags from a data root).

    Written as it runs: ``n_done`` after every stored chunk, ``heartbeat_at`` every few seconds
    by the process running it (``runner``). A job whose heartbeat has gone stale (its server
    was killed) is taken over by the next server that starts; its results are keyed by
    (scenario, planner config), so resuming never loses or duplicates one.
    """

    id: int | None = Field(default=None, primary_key=True)
    kind: str = Field(index=True)  # "evaluate" | "ingest"
    status: str = Field(default="queued", index=True)  # one of JOB_STATES
    params: dict[str, Any] = Field(sa_column=Column(JSON, nullable=False))
    n_total: int = 0  # work units: scenarios × planner configs, or bags
    n_done: int = 0
    n_done_at_start: int = 0  # n_done when the current attempt started (for the rate)
    attempts: int = 0  # how many times a runner has started it
    cancel_requested: bool = False
    error: str | None = None
    result: dict[str, Any] | None = Field(default=None, sa_column=Column(JSON, nullable=True))
    created_by: str | None = None  # token name
    runner: str | None = None  # "<host>:<pid>:<random>" of the process running it
    heartbeat_at: datetime | None = None
    created_at: datetime = Field(default_factory=_now)
    started_at: datetime | None = None  # of the current attempt
    finished_at: datetime | None = None
