"""A run directory (ARCHITECTURE.md section 5) as named, time-aligned arrays plus its ``run.json``.

:func:`load_run` reads ``bag/`` with :func:`iso_core.analysis.bag_reader.read_bag` (vectorised, a
3-minute 2 kHz run loads in a couple of seconds), aligns every array topic on the header stamps
they share (one message per topic per step, ARCHITECTURE.md section 3), checks the spacing against
``dt_ns`` of ``run.json`` and exposes the metadata.

Completeness: a run whose ``run.json`` outcome is not ``completed`` (aborted, or still ``running``
because the writer died), a truncated or corrupt bag, steps missing on some topic, or fewer steps
than ``run.json`` reports are refused with a :class:`~iso_core.analysis.errors.RunDataError`
(``recoverable=True``) unless ``allow_partial=True``; then the recorded part is returned with
``partial=True`` and a note per problem, and every result computed from it is marked partial.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import reduce
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iso_core.analysis.bag_reader import BagError, TopicData, read_bag
from iso_core.analysis.errors import RunDataError
from iso_core.sim.rundir import RUN_JSON, read_run_json

__all__ = [
    "ANALYSIS_TOPICS",
    "COMMAND_COMPUTED_TOPIC",
    "COMMAND_TOPIC",
    "GROUND_FIELDS",
    "GROUND_TOPIC",
    "REQUIRED_TOPICS",
    "SENSOR_TOPIC",
    "TRUTH_TOPIC",
    "RunData",
    "load_run",
]

Array = NDArray[np.float64]

GROUND_TOPIC = "/table/acceleration"
GROUND_FIELDS: dict[str, str] = {"x": "linear.x", "y": "linear.y"}
"""Achieved ground acceleration per axis [m/s^2] (truth) on :data:`GROUND_TOPIC`."""
SENSOR_TOPIC = "/plant/sensors"
TRUTH_TOPIC = "/plant/truth"
COMMAND_TOPIC = "/actuators/command"
COMMAND_COMPUTED_TOPIC = "/controller/command_computed"
REQUIRED_TOPICS: tuple[str, ...] = (GROUND_TOPIC, SENSOR_TOPIC, TRUTH_TOPIC)
"""Topics every isolab run bag has; a bag without them is not an isolab run."""
ANALYSIS_TOPICS: tuple[str, ...] = (*REQUIRED_TOPICS, COMMAND_TOPIC, COMMAND_COMPUTED_TOPIC)
"""Topics the evaluation reads (ground, outputs, commands)."""

_LEVEL = re.compile(r"^true_acc_(?P<level>.+)_(?P<dof>x|y|rz)$")


@dataclass(frozen=True)
class RunData:
    """One run: aligned topics (all with the same stamps), ``run.json`` and completeness.

    Attributes
    ----------
    run_dir
        The run directory.
    info
        ``run.json`` as read.
    dt
        Sample period [s] (``dt_ns`` of ``run.json``).
    stamps_ns
        int64 ``(n,)`` header stamps shared by every topic in :attr:`topics`.
    topics
        Topic name -> :class:`~iso_core.analysis.bag_reader.TopicData` restricted to ``stamps_ns``.
    partial
        True when only part of the run is here (see the module docstring); :attr:`notes` says why.
    notes
        One line per problem or remark found while loading.
    """

    run_dir: Path
    info: Mapping[str, Any]
    dt: float
    stamps_ns: NDArray[np.int64]
    topics: Mapping[str, TopicData]
    partial: bool = False
    notes: tuple[str, ...] = ()
    _where: dict[str, tuple[str, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        where: dict[str, list[str]] = {}
        for name, data in self.topics.items():
            if data.values.shape[0] != self.stamps_ns.shape[0]:
                raise RunDataError(f"{self.run_dir}: topic {name} is not aligned with the run's stamps")
            for channel in data.names:
                where.setdefault(channel, []).append(name)
        object.__setattr__(self, "_where", {k: tuple(v) for k, v in where.items()})

    # ------------------------------------------------------------------------------ metadata
    @property
    def n(self) -> int:
        """Number of aligned steps."""
        return int(self.stamps_ns.shape[0])

    @property
    def t(self) -> Array:
        """Time [s] of each aligned step."""
        return self.stamps_ns / 1e9

    @property
    def building(self) -> str:
        """Specimen of ``run.json`` (``two_story``, ``six_story``)."""
        return str(self.info["building"])

    @property
    def config(self) -> str:
        """Control configuration of ``run.json`` (passive, zeroed, active, ...)."""
        return str(self.info.get("config", "unknown"))

    @property
    def outcome(self) -> str:
        """``completed``, ``aborted`` or ``running`` (writer died), from ``run.json``."""
        return str(self.info.get("outcome", "unknown"))

    @property
    def excitation(self) -> Mapping[str, Any]:
        """The ``excitation`` block of ``run.json`` (kind, name, PGA, substitute ...)."""
        value = self.info.get("excitation")
        return value if isinstance(value, Mapping) else {}

    @property
    def direction(self) -> str:
        """Excitation direction, ``'y'`` or ``'xy'``."""
        return str(self.excitation.get("direction") or self.spec.get("direction") or "y")

    @property
    def spec(self) -> Mapping[str, Any]:
        """The ``spec`` block of ``run.json`` (the experiment as asked for; empty if absent)."""
        value = self.info.get("spec")
        return value if isinstance(value, Mapping) else {}

    @property
    def ground_axes(self) -> tuple[str, ...]:
        """Ground axes the excitation drives: ``('y',)`` or ``('x', 'y')``."""
        return ("x", "y") if self.direction == "xy" else ("y",)

    @property
    def ground_blwn(self) -> bool:
        """True for a ground band-limited white noise run (frequency-domain evaluation, SPEC 8)."""
        kind = str(self.excitation.get("kind", "")) + " " + str(self.excitation.get("excitation", ""))
        return "blwn" in kind.lower()

    def excitation_label(self) -> str:
        """Short description: ``'blwn 0.05 g'``, ``'record elcentro 0.2 g (substitute)'``."""
        ex = self.excitation
        kind = str(ex.get("kind", ex.get("excitation", "unknown")))
        if kind == "record":
            label = f"record {ex.get('name', ex.get('excitation', '?'))}"
            pga = ex.get("pga_g")
        elif "blwn" in kind:
            label, pga = "ground BLWN", ex.get("drive_peak_acc_g")
        elif kind == "none":
            label, pga = "table at rest", None
        else:
            label, pga = kind, None
        pga = _pga(pga)
        if pga is not None:
            label += f" {pga:g} g"
        if ex.get("substitute"):
            label += " (substitute)"
        return label

    def excitation_key(self) -> tuple[str, str, str, str]:
        """What must agree for two runs' time-domain responses to be comparable."""
        ex = self.excitation
        pga = _pga(ex.get("pga_g", ex.get("drive_peak_acc_g")))
        return (str(ex.get("kind", "")), str(ex.get("name", ex.get("excitation", ""))),
                "" if pga is None else f"{pga:.6g}", self.direction)

    # ------------------------------------------------------------------------------ channels
    def channel_names(self, topic: str) -> tuple[str, ...]:
        """Channel names of ``topic``."""
        return self._topic(topic).names

    def has_channel(self, name: str, topic: str | None = None) -> bool:
        """True if ``name`` exists (on ``topic``, or on exactly one topic)."""
        if topic is not None:
            return topic in self.topics and name in self.topics[topic].names
        return len(self._where.get(name, ())) == 1

    def channel(self, name: str, topic: str | None = None) -> Array:
        """Samples of channel ``name`` (a view).

        ``name`` may be qualified as ``'/actuators/command:y'``; unqualified names must be unique
        across the topics (sensor and truth names are; command joint names are not).
        """
        if topic is None and ":" in name:
            topic, name = name.rsplit(":", 1)
        if topic is None:
            found = self._where.get(name, ())
            if not found:
                raise RunDataError(f"{self.run_dir}: no channel {name!r} in the bag")
            if len(found) > 1:
                raise RunDataError(f"{self.run_dir}: channel {name!r} is on {', '.join(found)}: "
                                   f"qualify it as 'topic:{name}'")
            topic = found[0]
        data = self._topic(topic)
        try:
            return data.channel(name)
        except KeyError as err:
            raise RunDataError(f"{self.run_dir}: {err.args[0]}") from None

    def channels(self, names: Sequence[str], topic: str | None = None) -> Array:
        """``(n, len(names))`` samples of several channels."""
        if not names:
            return np.zeros((self.n, 0))
        return np.column_stack([self.channel(name, topic) for name in names])

    def ground_acceleration(self, axes: Sequence[str] | None = None) -> Array:
        """Achieved ground acceleration ``(n, len(axes))`` [m/s^2] (truth, :data:`GROUND_TOPIC`)."""
        axes = self.ground_axes if axes is None else tuple(axes)
        bad = [a for a in axes if a not in GROUND_FIELDS]
        if bad:
            raise RunDataError(f"unknown ground axis {bad[0]!r}; axes: {', '.join(GROUND_FIELDS)}")
        return self.channels([GROUND_FIELDS[a] for a in axes], GROUND_TOPIC)

    def levels(self) -> tuple[str, ...]:
        """Levels with truth accelerations, bottom up (``base``, ``1F``, ``2F`` ...)."""
        names = self.channel_names(TRUTH_TOPIC) if TRUTH_TOPIC in self.topics else ()
        found = [m.group("level") for m in map(_LEVEL.match, names) if m]
        return tuple(dict.fromkeys(found))

    def _topic(self, topic: str) -> TopicData:
        try:
            return self.topics[topic]
        except KeyError:
            raise RunDataError(f"{self.run_dir}: no topic {topic}; it has {', '.join(self.topics)}") from None


# --------------------------------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------------------------------


def _pga(value: Any) -> float | None:
    """A PGA [g] from run.json: a number, or per axis ``{'x': .., 'y': ..}`` (the largest)."""
    if isinstance(value, Mapping):
        numbers = [float(v) for v in value.values() if isinstance(v, int | float) and not isinstance(v, bool)]
        return max(numbers) if numbers else None
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return None


def _listed_topics(bag_dir: Path) -> set[str] | None:
    """Topic names listed in ``metadata.yaml`` (None if it is missing or unreadable)."""
    from ruamel.yaml import YAML, YAMLError

    try:
        doc = YAML(typ="safe").load((bag_dir / "metadata.yaml").read_text(encoding="utf-8"))
        items = doc["rosbag2_bagfile_information"]["topics_with_message_count"] or []
        return {str(item["topic_metadata"]["name"]) for item in items}
    except (OSError, UnicodeDecodeError, YAMLError, KeyError, TypeError):
        return None


def _dt_ns(run_dir: Path, info: Mapping[str, Any]) -> int:
    value = info.get("dt_ns")
    if value is None and isinstance(info.get("dt"), int | float):
        value = round(float(info["dt"]) * 1e9)
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise RunDataError(f"{run_dir / RUN_JSON}: no positive dt_ns / dt; not an isolab run.json")
    return int(value)


def load_run(run_dir: Path | str, *, allow_partial: bool = False, topics: Iterable[str] | None = None) -> RunData:
    """Read a run directory into :class:`RunData`.

    Parameters
    ----------
    run_dir
        Directory with ``run.json`` and ``bag/`` (ARCHITECTURE.md section 5).
    allow_partial
        Analyse an aborted run, a truncated bag or a run with missing steps; the result then has
        ``partial=True`` and notes saying what is missing. Default: refuse them.
    topics
        Topics to read, if the bag has them, besides :data:`REQUIRED_TOPICS` (default: every
        topic of the bag). :data:`ANALYSIS_TOPICS` is what :mod:`iso_core.analysis.evaluation` needs;
        fewer topics load faster (less decoding, less memory).

    Raises
    ------
    RunDataError
        No such directory, no or broken ``run.json``, no bag, a foreign bag (no isolab topics),
        stamps not on the ``dt`` grid; and, unless ``allow_partial``, any incompleteness
        (``recoverable=True``).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDataError(f"{run_dir}: no such run directory")
    try:
        info = read_run_json(run_dir)
    except (FileNotFoundError, ValueError) as err:
        raise RunDataError(str(err).splitlines()[0]) from None
    if not isinstance(info.get("building"), str):
        raise RunDataError(f"{run_dir / RUN_JSON}: no 'building'; not an isolab run.json")
    dt_ns = _dt_ns(run_dir, info)
    notes: list[str] = []
    problems: list[str] = []
    outcome = str(info.get("outcome", "unknown"))
    if outcome != "completed":
        reason = str(info.get("reason") or "")
        what = ("did not finish (run.json still says 'running': the run crashed or is in progress)"
                if outcome == "running" else f"was {outcome}{': ' + reason if reason else ''}")
        message = f"{run_dir}: run {what}"
        if not allow_partial:
            raise RunDataError(message, recoverable=True)
        problems.append(f"run {what}")
    bag_dir = run_dir / "bag"
    if not bag_dir.is_dir():
        raise RunDataError(f"{run_dir}: no bag/ directory (a run directory holds bag/ and {RUN_JSON})")
    wanted = None
    if topics is not None:
        present = _listed_topics(bag_dir)
        wanted = tuple(t for t in dict.fromkeys((*REQUIRED_TOPICS, *topics))
                       if present is None or t in present or t in REQUIRED_TOPICS)
        if present is None:
            wanted = None  # no metadata.yaml (truncated bag): read what is there
    try:
        bag = read_bag(bag_dir, topics=wanted, allow_truncated=allow_partial)
    except BagError as err:
        text = str(err).splitlines()[0]
        recoverable = "truncated" in text or "corrupt" in text or "allow_truncated" in text
        # drop read_bag's own hints (allow_truncated=...): load_run's is allow_partial
        text = re.split(r"; (?:read_bag\(|allow_truncated=True)", text)[0]
        missing_part = text.split("; it has")[0]
        if "missing topics" in text and any(name in missing_part for name in REQUIRED_TOPICS):
            # a foreign bag lacks the isolab topics: say so plainly
            raise RunDataError(f"{bag_dir}: not an isolab run bag ({text.split(': ', 1)[-1]})") from None
        raise RunDataError(text, recoverable=recoverable) from None
    if not bag.complete:
        problems.append(f"bag incomplete: {bag.problem}")
    missing = [name for name in REQUIRED_TOPICS if name not in bag.topics or len(bag.topics[name]) == 0]
    if missing:
        raise RunDataError(f"{bag_dir}: not an isolab run bag: no messages on {', '.join(missing)} "
                           f"(it has {', '.join(bag.topics) or 'no topics'})")
    arrays: dict[str, TopicData] = {}
    for name, data in bag.topics.items():
        if data.values.ndim != 2 or data.values.shape[1] == 0:
            continue  # diagnostics and other non-array topics
        if len(data) == 0:
            notes.append(f"topic {name} has no messages (ignored)")
            continue
        if bool(np.any(np.diff(data.stamps_ns) <= 0)):
            raise RunDataError(f"{bag_dir}: topic {name} has repeated or decreasing stamps; "
                               "one message per topic per step expected")
        arrays[name] = data
    stamps, problem = _align(arrays, dt_ns, bag_dir)
    if problem:
        problems.append(problem)
    expected = info.get("steps")
    if isinstance(expected, int) and not isinstance(expected, bool) and stamps.size < expected:
        problems.append(f"the bag holds {stamps.size} of the {expected} steps run.json reports")
    if problems and not allow_partial:
        raise RunDataError(f"{run_dir}: {problems[0]}", recoverable=True)
    aligned = {name: _restrict(data, stamps) for name, data in arrays.items()}
    return RunData(run_dir=run_dir, info=info, dt=dt_ns / 1e9, stamps_ns=stamps, topics=aligned,
                   partial=bool(problems), notes=tuple(problems + notes))


def _align(arrays: Mapping[str, TopicData], dt_ns: int, bag_dir: Path) -> tuple[NDArray[np.int64], str]:
    """Stamps shared by all topics, cut to the longest gap-free stretch; and a problem line or ''."""
    stamps = reduce(lambda a, b: np.intersect1d(a, b, assume_unique=True),
                    [d.stamps_ns for d in arrays.values()])
    if stamps.size < 2:
        raise RunDataError(f"{bag_dir}: the topics share {stamps.size} time stamp(s); nothing to analyse")
    problem = ""
    longest = max(len(d) for d in arrays.values())
    if stamps.size < longest:
        counts = ", ".join(f"{name} {len(d)}" for name, d in arrays.items() if len(d) != stamps.size)
        problem = f"steps missing on some topics ({counts}; {stamps.size} common steps)"
    steps = np.diff(stamps)
    if bool(np.all(steps == steps[0])) and int(steps[0]) != dt_ns:
        raise RunDataError(f"{bag_dir}: stamps are {int(steps[0])} ns apart but run.json says dt_ns = {dt_ns}")
    breaks = np.flatnonzero(steps != dt_ns)
    if breaks.size:
        edges = np.concatenate(([0], breaks + 1, [stamps.size]))
        k = int(np.argmax(np.diff(edges)))
        kept = stamps[edges[k]:edges[k + 1]]
        gap = f"{breaks.size} gap(s) in the common stamps; kept the longest gap-free stretch " \
              f"({kept.size} of {stamps.size} steps, t = {kept[0] / 1e9:.4f} - {kept[-1] / 1e9:.4f} s)"
        problem = f"{problem}; {gap}" if problem else gap
        stamps = kept
    return stamps, problem


def _restrict(data: TopicData, stamps: NDArray[np.int64]) -> TopicData:
    """``data`` at ``stamps`` (all present in ``data.stamps_ns``, which is increasing)."""
    if data.stamps_ns.shape == stamps.shape and bool(np.all(data.stamps_ns == stamps)):
        return data
    idx = np.searchsorted(data.stamps_ns, stamps)
    return TopicData(data.topic, data.msgtype, stamps, data.names, data.values[idx], data.log_times_ns[idx])
