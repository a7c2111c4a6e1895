"""Ingest SCAND-style ROS1 bags: stream the needed topics into per-bag arrays, extract the
scenarios, and record everything in the database in one transaction.

Nothing half-written survives a failure: arrays are streamed into a temporary folder that is
renamed into place only when complete, and database rows are committed only after that (the
folder is removed again if the commit fails). An unchanged bag (same SHA-256, same ingest
parameters) is not ingested twice.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import uuid
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import closing
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1 import ReaderError
from sqlalchemy import insert
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.data.bag_arrays import (
    POINT_LIMIT_M,
    POINT_SCALE_M,
    BagArrays,
    BagArraysError,
    BagArraysWriter,
)
from server.data.bag_stream import iter_raw
from server.data.frames import yaw_from_quaternion
from server.data.odometry_wire import ODOMETRY_MD5, parse_odometry
from server.data.pointcloud import BaseCmDecoder
from server.data.ros1_wire import (
    JOY_MD5,
    PEOPLE_MD5,
    POINTCLOUD2_MD5,
    parse_joy,
    parse_people,
    parse_pointcloud2,
)
from server.data.scenarios import ScenarioParams, build_scenario, extract_scenarios, path_length_m
from server.data.sidecar import (
    SITUATIONS_FILE,
    TAGS_FILE,
    Situation,
    labels_for,
    read_situations,
    read_tags,
)
from server.data.tf_tree import StaticTfTree, extrinsics_matrix
from server.data.topic_map import (
    Extrinsics,
    RobotTopics,
    TopicMap,
    load_topic_map,
    recognise_robot,
)
from server.db.models import Bag, BagLabel, Dataset, Scenario, ScenarioLabel

log = logging.getLogger(__name__)

INGEST_VERSION = 1  # bump when the arrays or scenario rows change meaning
ODOM_TYPE = "nav_msgs/msg/Odometry"
CLOUD_TYPE = "sensor_msgs/msg/PointCloud2"
JOY_TYPE = "sensor_msgs/msg/Joy"
ROS1_MAGIC = b"#ROSBAG V2.0\n"
# How the main pass reads each wanted connection ("fast": straight from the wire bytes).
_CAMERA, _FAST_ODOM, _ODOM, _FAST_CLOUD, _CLOUD, _FAST_JOY, _JOY, _FAST_PEOPLE, _PEOPLE = range(9)


class IngestError(RuntimeError):
    """A bag that cannot be ingested; the message names the file and the reason."""


@dataclass(frozen=True)
class IngestOptions:
    """How bags are read. Everything here is part of the stored ingest parameters."""

    robot: str | None = None  # force the robot instead of recognising it
    topic_map_path: Path | None = None  # None: the shipped server/data/robots.yaml
    lidar_extrinsics: Extrinsics | None = None  # override the robot's default extrinsics
    scenario: ScenarioParams = field(default_factory=ScenarioParams)
    tags_csv: Path | None = None  # None: tags.csv beside the bag, if present
    situations_csv: Path | None = None  # None: situations.csv beside the bag, if present

    def params(self, topic_map: TopicMap) -> dict[str, Any]:
        """The parameters that determine the ingest result (hashed to detect re-ingest)."""
        return {
            "ingest_version": INGEST_VERSION,
            "robot_forced": self.robot,
            "topic_map_sha256": topic_map.digest,
            "lidar_extrinsics": asdict(self.lidar_extrinsics) if self.lidar_extrinsics else None,
            "scenario": asdict(self.scenario),
        }


@dataclass
class IngestOutcome:
    """What happened to one input file."""

    path: Path
    status: str  # "ingested" | "skipped" | "failed"
    message: str = ""
    bag_id: int | None = None
    robot: str | None = None
    n_scenarios: int = 0
    warnings: list[str] = field(default_factory=list)


ProgressFn = Callable[[str, float], None]  # (file name, fraction of this bag done)


def find_bags(paths: Iterable[Path]) -> list[Path]:
    """Expand folders into the ``*.bag`` files below them (sorted); keep files as given."""
    out: list[Path] = []
    for p in paths:
        if p.is_dir():
            out.extend(sorted(q for q in p.rglob("*.bag") if q.is_file()))
        else:
            out.append(p)
    return out


def sha256_file(path: Path, chunk_bytes: int = 4 << 20) -> str:
    """SHA-256 of a file. Reading and hashing release the GIL; 4 MB chunks stay in the CPU
    cache between the copy and the hash (16 MB ones cost a sixth more CPU), yet are few
    enough that waiting for the GIL beside the ingest loop costs little. Not memory-mapped:
    a bag truncated while it is read must fail the read, not kill the process (SIGBUS)."""
    digest = hashlib.sha256()
    buf = bytearray(chunk_bytes)
    view = memoryview(buf)
    with path.open("rb", buffering=0) as fh:
        while n := fh.readinto(buf):
            digest.update(view[:n])
    return digest.hexdigest()


def _stamp_ns(msg: Any, t_bag_ns: int) -> int:
    stamp = msg.header.stamp
    t = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return t if t > 0 else t_bag_ns


def _first_with_messages(topics: Sequence[str], counts: dict[str, int]) -> str | None:
    return next((t for t in topics if counts.get(t, 0) > 0), None)


def _get_or_create_dataset(session: Session, name: str) -> Dataset:
    ds = session.exec(select(Dataset).where(Dataset.name == name)).first()
    if ds is None:
        ds = Dataset(name=name)
        session.add(ds)
        session.flush()
    return ds


def _sidecar_labels(path: Path, opts: IngestOptions) -> tuple[list[str], list[Situation]]:
    tags_csv = opts.tags_csv or path.parent / TAGS_FILE
    sit_csv = opts.situations_csv or path.parent / SITUATIONS_FILE
    tags = labels_for(path.name, read_tags(tags_csv)) if tags_csv.is_file() else []
    sits = labels_for(path.name, read_situations(sit_csv)) if sit_csv.is_file() else []
    return tags, sits


def _read_bag(
    path: Path,
    writer: BagArraysWriter,
    topic_map: TopicMap,
    opts: IngestOptions,
    progress: ProgressFn | None,
) -> dict[str, Any]:
    """Stream one bag into ``writer``; return the metadata for meta.json."""
    warnings: list[str] = []
    with path.open("rb") as fh:
        magic = fh.read(len(ROS1_MAGIC))
    if magic != ROS1_MAGIC:
        raise IngestError(f"{path}: not a ROS1 bag (file does not start with '#ROSBAG V2.0')")
    if path.suffix != ".bag":
        raise IngestError(f"{path}: ROS1 bag files must be named *.bag (rosbags relies on it)")
    try:
        reader = AnyReader([path])
        reader.open()
    except (AnyReaderError, ReaderError) as exc:
        reason = str(exc).strip() or type(exc).__name__
        if "magic" in reason.lower():
            reason = "not a ROS1 bag (file magic is not '#ROSBAG V2.0')"
        elif "empty" in reason.lower():
            reason = "file is empty"
        elif "index" in reason.lower() or "damaged" in reason.lower():
            reason = f"truncated or corrupt bag ({reason}); `rosbag reindex` may recover it"
        raise IngestError(f"{path}: {reason}") from exc
    try:
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        if opts.robot is not None:
            if opts.robot not in topic_map.robots:
                known = ", ".join(topic_map.robots)
                raise IngestError(f"{path}: unknown robot '{opts.robot}' (topic map has: {known})")
            robot_name, how = opts.robot, "forced by --robot"
        else:
            robot_name, how = recognise_robot(counts, path.name, topic_map)
            if robot_name is None:
                raise IngestError(
                    f"{path}: unknown robot ({how}; bag topics: {', '.join(sorted(counts))}); "
                    "pass --robot " + "|".join(topic_map.robots)
                )
        robot = topic_map.robots[robot_name]
        odom_topic = _first_with_messages(robot.odometry, counts)
        if odom_topic is None:
            raise IngestError(
                f"{path}: no odometry: none of {', '.join(robot.odometry)} has messages "
                f"(robot {robot_name}; bag topics: {', '.join(sorted(counts)) or 'none'})"
            )
        lidar_topic = _first_with_messages(robot.lidar, counts)
        if lidar_topic is None:
            warnings.append(
                f"no LiDAR ({', '.join(robot.lidar)} absent or empty): "
                "ingested with odometry only, has_lidar=false"
            )
        joy_topic = _first_with_messages(robot.joystick, counts)
        camera_topics = [t for t in robot.cameras if counts.get(t, 0) > 0]
        synthetic = counts.get(topic_map.synthetic_marker, 0) > 0
        people_topic = topic_map.people_gt if counts.get(topic_map.people_gt, 0) > 0 else None

        def conns(topic: str | None) -> list[Any]:
            return [c for c in reader.connections if topic is not None and c.topic == topic]

        # TF pre-pass: all of /tf_static, and /tf for the first seconds (enough for extrinsics).
        tree = StaticTfTree()
        tf_static = conns("/tf_static")
        if tf_static:
            for c, _t, raw in reader.messages(connections=tf_static):
                tree.add_message(reader.deserialize(raw, c.msgtype))
        tf_dyn = conns("/tf")
        if tf_dyn:
            stop = reader.start_time + 3_000_000_000
            for c, _t, raw in reader.messages(connections=tf_dyn, stop=stop):
                tree.add_message(reader.deserialize(raw, c.msgtype))

        odom_conns, lidar_conns, joy_conns = conns(odom_topic), conns(lidar_topic), conns(joy_topic)
        for c in odom_conns:
            if c.msgtype != ODOM_TYPE:
                raise IngestError(
                    f"{path}: {odom_topic} has type {c.msgtype}, expected {ODOM_TYPE}"
                )
        for c in lidar_conns:
            if c.msgtype != CLOUD_TYPE:
                raise IngestError(
                    f"{path}: {lidar_topic} has type {c.msgtype}, expected {CLOUD_TYPE}"
                )
        camera_ids = {c.id: c.topic for t in camera_topics for c in conns(t)}
        people_conns = conns(people_topic)
        wanted = odom_conns + lidar_conns + joy_conns + people_conns
        wanted += [c for c in reader.connections if c.id in camera_ids]
        # One dispatch per message: what each wanted connection is, and how it is read.
        # Later assignments win: cameras, then odometry, LiDAR, joystick, people.
        kinds = {c.id: _FAST_PEOPLE if c.digest == PEOPLE_MD5 else _PEOPLE for c in people_conns}
        kinds.update({c.id: _FAST_JOY if c.digest == JOY_MD5 else _JOY for c in joy_conns})
        kinds.update(
            {c.id: _FAST_CLOUD if c.digest == POINTCLOUD2_MD5 else _CLOUD for c in lidar_conns}
        )
        kinds.update({c.id: _FAST_ODOM if c.digest == ODOMETRY_MD5 else _ODOM for c in odom_conns})
        kinds.update(dict.fromkeys(camera_ids, _CAMERA))
        lidar = _LidarFrames(tree, robot, opts, warnings)
        _main_pass(reader, wanted, kinds, camera_ids, writer, lidar, path.name, progress)
        writer.close()
        if writer.scan_errors:
            n_bad = len(writer.scan_errors)
            warnings.append(
                f"{lidar_topic}: skipped {n_bad} undecodable cloud(s); "
                f"first: {writer.scan_errors[0]}"
            )
        if len(writer.odom_t_ns) < 2:
            raise IngestError(f"{path}: no odometry: {odom_topic} has fewer than 2 messages")
        return {
            "robot": robot_name,
            "robot_recognised_by": how,
            "topics": {
                "odometry": odom_topic,
                "lidar": lidar_topic,
                "joystick": joy_topic,
                "people_gt": people_topic,
            },
            "base_frame": robot.base_frame,
            "has_lidar": bool(lidar_topic) and len(writer.scan_t_ns) > 0,
            "synthetic": synthetic or people_topic is not None,
            "extrinsics": {
                f: {"source": lidar.source[f], "T_base_lidar": T.tolist()}
                for f, T in lidar.T_base_lidar.items()
            },
            "warnings": warnings,
            "bag_start_ns": reader.start_time,
            "bag_end_ns": reader.end_time,
        }
    finally:
        reader.close()


class _LidarFrames:
    """T_base_lidar per cloud frame: from TF, else the configured extrinsics (with a warning)."""

    def __init__(
        self, tree: StaticTfTree, robot: RobotTopics, opts: IngestOptions, warnings: list[str]
    ) -> None:
        self.tree, self.robot, self.opts, self.warnings = tree, robot, opts, warnings
        self.T_base_lidar: dict[str, np.ndarray] = {}
        self.source: dict[str, str] = {}
        self._decoders: dict[str, BaseCmDecoder] = {}

    def decoder(self, frame_id: str) -> BaseCmDecoder:
        """The decoder into base_link centimetres for a cloud's ``header.frame_id``."""
        decoder = self._decoders.get(frame_id)
        if decoder is None:
            T = self._T(frame_id.lstrip("/") or "velodyne")
            decoder = self._decoders[frame_id] = BaseCmDecoder(T, POINT_SCALE_M, POINT_LIMIT_M)
        return decoder

    def _T(self, frame: str) -> np.ndarray:
        T = self.T_base_lidar.get(frame)
        if T is not None:
            return T
        base = self.robot.base_frame
        T = self.tree.lookup(base, frame)
        if T is None:
            ext = self.opts.lidar_extrinsics or self.robot.lidar_extrinsics
            T = extrinsics_matrix(ext)
            src = "--lidar-extrinsics" if self.opts.lidar_extrinsics else "robot default"
            self.source[frame] = src
            self.warnings.append(
                f"no TF from '{frame}' to '{base}' in /tf or /tf_static: "
                f"using {src} extrinsics xyz_m={list(ext.xyz_m)} rpy_deg={list(ext.rpy_deg)}"
            )
        else:
            self.source[frame] = "tf"
        self.T_base_lidar[frame] = T
        return T


def _main_pass(
    reader: AnyReader,
    wanted: list[Any],
    kinds: dict[int, int],
    camera_ids: dict[int, str],
    writer: BagArraysWriter,
    lidar: _LidarFrames,
    name: str,
    progress: ProgressFn | None,
) -> None:
    """Every message of ``wanted`` into ``writer``, in rosbags' order.

    The connections whose md5 has a direct wire reader skip the generic deserialiser; clouds
    are decoded and written by the writer's worker thread while this one reads on.
    """
    bag1 = reader.readers[0]
    assert isinstance(bag1, Ros1Reader)  # the file magic was checked
    msgtypes = {c.id: c.msgtype for c in wanted}
    total = max(sum(c.msgcount for c in wanted), 1)
    done = 0
    with closing(iter_raw(bag1, [c.id for c in wanted])) as messages:
        for cid, t_bag, raw in messages:
            done += 1
            if progress is not None and done % 500 == 0:
                progress(name, done / total)
            kind = kinds[cid]
            if kind == _CAMERA:
                # Indexed by bag time, not deserialised: the frame is fetched later by time.
                writer.add_camera(camera_ids[cid], t_bag)
                continue
            if kind == _FAST_ODOM:
                stamp, x, y, yaw, v, w = parse_odometry(raw)
                writer.add_odom(stamp if stamp > 0 else t_bag, x, y, yaw, v, w)
                continue
            if kind == _FAST_JOY:
                stamp, axes, buttons = parse_joy(raw)
                writer.add_joy(stamp if stamp > 0 else t_bag, axes, buttons)
                continue
            if kind == _FAST_PEOPLE:
                stamp, names, xyv = parse_people(raw)
                writer.add_people(stamp if stamp > 0 else t_bag, names, xyv)
                continue
            if kind == _FAST_CLOUD:
                cloud: Any = parse_pointcloud2(raw)
                stamp = cloud.stamp_ns if cloud.stamp_ns > 0 else t_bag
                frame_id = cloud.frame_id
            else:
                msg: Any = reader.deserialize(bytes(raw), msgtypes[cid])
                stamp = _stamp_ns(msg, t_bag)
                if kind == _ODOM:
                    p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
                    yaw = float(yaw_from_quaternion(q.x, q.y, q.z, q.w))
                    writer.add_odom(stamp, p.x, p.y, yaw, tw.linear.x, tw.angular.z)
                    continue
                if kind == _JOY:
                    writer.add_joy(stamp, np.asarray(msg.axes), np.asarray(msg.buttons))
                    continue
                if kind == _PEOPLE:
                    people = msg.people
                    xyv = np.array(
                        [[h.position.x, h.position.y, h.velocity.x, h.velocity.y] for h in people],
                        dtype=np.float32,
                    ).reshape(-1, 4)
                    writer.add_people(stamp, [h.name for h in people], xyv)
                    continue
                cloud, frame_id = msg, msg.header.frame_id
            # A direct cloud's payload is a view into its bag chunk: the writer bounds the
            # scans in flight, and so the chunks kept alive.
            writer.add_scan(stamp, partial(lidar.decoder(frame_id), cloud))


def ingest_bag(
    path: Path,
    dataset: str,
    *,
    engine: Engine,
    arrays_root: Path,
    home: Path,
    opts: IngestOptions | None = None,
    topic_map: TopicMap | None = None,
    progress: ProgressFn | None = None,
) -> IngestOutcome:
    """Ingest one bag into ``dataset``. Never raises for bad input: see ``IngestOutcome``."""
    opts = opts or IngestOptions()
    path = Path(path)
    try:
        topic_map = topic_map or load_topic_map(opts.topic_map_path)
        if not path.exists():
            raise IngestError(f"{path}: no such file")
        if not path.is_file():
            raise IngestError(f"{path}: not a regular file")
        if path.stat().st_size == 0:
            raise IngestError(f"{path}: file is empty")
        tags, situations = _sidecar_labels(path, opts)
        params = opts.params(topic_map)
        params_hash = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()
        size = path.stat().st_size
        # Hash in a thread while the bag streams (hashlib releases the GIL): identity for free.
        with ThreadPoolExecutor(max_workers=1) as pool:
            sha_future = pool.submit(sha256_file, path)
            with Session(engine) as session:
                same_size = session.exec(
                    select(Bag.id)
                    .join(Dataset)
                    .where(
                        Dataset.name == dataset,
                        Bag.size_bytes == size,
                        Bag.params_hash == params_hash,
                    )
                ).first()
            if same_size is not None:  # maybe unchanged: settle it before reading anything
                skipped = _unchanged(engine, home, path, dataset, sha_future.result(), params_hash)
                if skipped is not None:
                    return skipped
            arrays_root.mkdir(parents=True, exist_ok=True)
            writer = BagArraysWriter(arrays_root / f".tmp-{os.getpid()}-{uuid.uuid4().hex[:12]}")
            try:
                meta = _read_bag(path, writer, topic_map, opts, progress)
                sha = sha_future.result()
                t0 = int(min(writer.odom_t_ns))
                meta.update(
                    t0_ns=t0,
                    source_path=str(path.resolve()),
                    file_name=path.name,
                    sha256=sha,
                    ingest_params=params,
                    n_odom=len(writer.odom_t_ns),
                    n_scans=len(writer.scan_t_ns),
                    duration_s=(max(writer.odom_t_ns) - t0) * 1e-9,
                )
                skipped = _unchanged(engine, home, path, dataset, sha, params_hash)
                if skipped is not None:
                    writer.abort()
                    return skipped
                rel_dir = Path("arrays") / f"{sha[:16]}-{params_hash[:8]}"
                final_dir = home / rel_dir
                reused = (final_dir / "meta.json").is_file()  # same bag in another dataset
                if reused:
                    writer.abort()
                    meta = json.loads((final_dir / "meta.json").read_text())
                else:
                    writer.finish(meta)
                    writer.commit(final_dir)
            except BaseException:
                writer.abort()
                raise
        arrays = BagArrays(final_dir)
        try:
            bag_id, n_scen = _store(
                arrays,
                path,
                dataset,
                sha,
                params,
                params_hash,
                rel_dir,
                tags,
                situations,
                opts.scenario,
                engine,
                meta,
            )
        except BaseException:
            if not reused:
                import shutil

                shutil.rmtree(final_dir, ignore_errors=True)
            raise
        if progress is not None:
            progress(path.name, 1.0)
        return IngestOutcome(
            path,
            "ingested",
            "",
            bag_id=bag_id,
            robot=meta["robot"],
            n_scenarios=n_scen,
            warnings=list(meta.get("warnings", [])),
        )
    except IngestError as exc:
        return IngestOutcome(path, "failed", str(exc))
    except (BagArraysError, ValueError, OSError) as exc:
        return IngestOutcome(path, "failed", f"{path}: {exc}")
    except Exception as exc:  # a damaged bag can fail deep inside the reader
        log.debug("ingest of %s failed", path, exc_info=True)
        return IngestOutcome(
            path, "failed", f"{path}: unreadable bag ({type(exc).__name__}: {exc})"
        )


def _unchanged(
    engine: Engine, home: Path, path: Path, dataset: str, sha: str, params_hash: str
) -> IngestOutcome | None:
    """The "skipped" outcome when this exact bag was already ingested with these parameters."""
    with Session(engine) as session:
        existing = session.exec(
            select(Bag)
            .join(Dataset)
            .where(Dataset.name == dataset, Bag.sha256 == sha, Bag.params_hash == params_hash)
        ).first()
    if existing is None or not (home / existing.arrays_dir / "meta.json").is_file():
        return None
    return IngestOutcome(
        path,
        "skipped",
        "unchanged (same SHA-256 and parameters)",
        bag_id=existing.id,
        robot=existing.robot,
    )


def _store(
    arrays: BagArrays,
    path: Path,
    dataset: str,
    sha: str,
    params: dict[str, Any],
    params_hash: str,
    rel_dir: Path,
    tags: list[str],
    situations: list[Situation],
    sp: ScenarioParams,
    engine: Engine,
    meta: dict[str, Any],
) -> tuple[int, int]:
    """Insert the bag, its labels and its scenarios in one transaction."""
    indices = extract_scenarios(arrays.odom_t_ns, arrays.poses, sp)
    t0 = int(meta["t0_ns"])
    with Session(engine) as session:
        ds = _get_or_create_dataset(session, dataset)
        assert ds.id is not None  # flushed
        # A row whose arrays were deleted is stale: replace it (its scenarios cascade away).
        for stale in session.exec(
            select(Bag).where(
                Bag.dataset_id == ds.id, Bag.sha256 == sha, Bag.params_hash == params_hash
            )
        ).all():
            session.delete(stale)
        session.flush()
        bag = Bag(
            dataset_id=ds.id,
            file_name=path.name,
            source_path=str(path.resolve()),
            sha256=sha,
            size_bytes=path.stat().st_size,
            robot=meta["robot"],
            has_lidar=meta["has_lidar"],
            synthetic=meta["synthetic"],
            duration_s=meta["duration_s"],
            t0_ns=t0,
            n_odom=meta["n_odom"],
            n_scans=meta["n_scans"],
            arrays_dir=str(rel_dir),
            params_hash=params_hash,
            ingest_params=params,
            tags=tags,
            warnings=list(meta.get("warnings", [])),
            history_s=sp.history_s,
            goal_distance_m=sp.goal_distance_m,
            stride_s=sp.stride_s,
        )
        session.add(bag)
        session.flush()
        assert bag.id is not None
        for s in situations:
            session.add(
                BagLabel(bag_id=bag.id, label=s.label, t_start_s=s.t_start_s, t_end_s=s.t_end_s)
            )
        t_ns = arrays.odom_t_ns
        tag_set = set(tags)
        tag_labels = sorted(tag_set)
        rows: list[dict[str, Any]] = []
        for idx in indices:
            sc = build_scenario(
                arrays, idx.odom_index, idx.goal_index, history_s=sp.history_s, with_scans=False
            )
            t_s = (int(t_ns[idx.odom_index]) - t0) * 1e-9
            t_goal_s = (int(t_ns[idx.goal_index]) - t0) * 1e-9
            # A situation labels the scenarios whose demonstration overlaps it in time.
            sit_labels = sorted(
                {s.label for s in situations if s.t_start_s <= t_goal_s and s.t_end_s >= t_s}
            )
            rows.append(
                {
                    "bag_id": bag.id,
                    "k": idx.k,
                    "t_s": t_s,
                    "t_ns": int(t_ns[idx.odom_index]),
                    "odom_index": idx.odom_index,
                    "goal_index": idx.goal_index,
                    "x_odom": float(sc.pose_odom[0]),
                    "y_odom": float(sc.pose_odom[1]),
                    "yaw_odom": float(sc.pose_odom[2]),
                    "goal_x_odom": float(sc.goal_odom[0]),
                    "goal_y_odom": float(sc.goal_odom[1]),
                    "goal_x_robot": float(sc.goal_robot[0]),
                    "goal_y_robot": float(sc.goal_robot[1]),
                    "demo_length_m": path_length_m(sc.demo_robot),
                    "labels": tag_labels + [x for x in sit_labels if x not in tag_set],
                }
            )
        # Bulk statements, not ORM objects: building and flushing thousands of SQLModel rows
        # costs more than the rest of ingest's bookkeeping. Ids come back in row order.
        if rows:
            ids = session.scalars(
                insert(Scenario).returning(col(Scenario.id), sort_by_parameter_order=True), rows
            ).all()
            labels = [
                {
                    "scenario_id": sid,
                    "label": lab,
                    "source": "tag" if lab in tag_set else "situation",
                }
                for sid, row in zip(ids, rows, strict=True)
                for lab in row["labels"]
            ]
            if labels:
                session.execute(insert(ScenarioLabel), labels)
        session.commit()
        return bag.id, len(rows)


def ingest_paths(
    paths: Sequence[Path],
    dataset: str,
    *,
    engine: Engine,
    home: Path,
    opts: IngestOptions | None = None,
    progress: ProgressFn | None = None,
) -> list[IngestOutcome]:
    """Ingest every bag found in ``paths``; one bad bag never stops the others."""
    opts = opts or IngestOptions()
    try:
        topic_map = load_topic_map(opts.topic_map_path)
    except ValueError as exc:
        return [IngestOutcome(Path(p), "failed", str(exc)) for p in paths]
    bags = find_bags([Path(p) for p in paths])
    return [
        ingest_bag(
            b,
            dataset,
            engine=engine,
            arrays_root=home / "arrays",
            home=home,
            opts=opts,
            topic_map=topic_map,
            progress=progress,
        )
        for b in bags
    ]
