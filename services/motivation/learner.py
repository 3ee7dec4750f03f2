"""The learner: IAC's regions with a memory-based expert each, usable without zenoh.

    from curiobot.services.motivation import Learner
    learner = Learner(sm_dim=28, s_dim=25, seed=0, bins=MotorBins(offset=25))
    obs = learner.observe(sm, s)   # predict s from sm, then learn; region, bin, error, LP
    learner.region_of(sm)          # which leaf a point falls in
    learner.regions()              # leaves: box, exemplar count, mean error, LP
    learner.save("state.npz"); Learner.load("state.npz")

All inputs are expected normalised to [0, 1]. Learning progress is kept per (leaf,
motor bin) (``curiobot.shared.bins``; one bin by default, IAC as published): the error of an
exemplar goes to its leaf's history and to the history of its bin in that leaf, and a
split gives each child the errors its own exemplars arrived with (every leaf's memory keeps
them beside the exemplars), each of its cells worth its parent's value until tried again
(``[motivation] split_histories = "held"``, the default; ``"own"`` without the held value;
``"parent"``, IAC as published, hands every history of the parent to both children); the
``Split`` carries the children's values to action selection. With ``[motivation.errors] kind = "loo"`` the
histories take, instead of the new exemplar's error on arrival, the mean leave-one-out
error of the leaf's expert on up to ``sample`` of that cell's exemplars after it has
learnt the new one: the same exemplars re-predicted, so noise stays flat, the mastered
stays at 0, and a fall is what the expert has learnt (the issue's "progress measured on
the same exemplars"; IAC's arrival errors also rise whenever new states enter a cell).
Everything is deterministic: the seed is kept in the state for callers that derive their
own generators from it.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from curiobot.services.motivation.expert import Memory, loo_errors, predict
from curiobot.services.motivation.progress import ErrorHistory, progress_for
from curiobot.services.motivation.regions import Region, best_cut, split
from curiobot.shared.bins import MotorBins, one_bin
from curiobot.shared.config import LeaveOneOutErrors, MotivationConfig
from curiobot.shared.loading import from_dict
from curiobot.shared.messages import RegionInfo, Split

FORMAT = "curiobot-learner"
VERSION = 3
"""3: the error histories in one array beside the exemplars (version 2 had them in the JSON
header, which cost a checkpoint ~40% of its time; it is still read); 2: error histories per
motor bin (version 1 had one per region)."""
READS = (2, 3)


class LearnerFileError(ValueError):
    """A saved learner file is corrupt, of another format, or of another version."""


@dataclass(frozen=True)
class Observation:
    """What one exemplar taught: its leaf (before any split) and motor bin, the error, and
    the mean error and learning progress of that (leaf, bin), any split."""

    region: int
    """the leaf region that held SM when the exemplar arrived (before any split it caused)."""
    error: float
    """the squared distance between S and the expert's prediction of it, before learning it."""
    mean_error: float
    """the mean error of that (leaf, bin) after this error."""
    lp: float
    """the learning progress of that (leaf, bin) after this error (eq. 2's windows, or the measure
    ``[motivation.progress]`` names)."""
    split: Split | None
    """the split this exemplar caused (None: none)."""
    bin: int = 0
    """the motor bin of SM (shared/bins.py; 0 with one bin)."""
    seen: int = 0
    """errors that (leaf, bin) has seen, this one included."""


class Learner:
    """IAC's tree of regions over SM space, an expert per leaf, LP per (leaf, motor bin)."""

    def __init__(
        self, sm_dim: int, s_dim: int, cfg: MotivationConfig | None = None, seed: int = 0, bins: MotorBins | None = None
    ) -> None:
        if sm_dim < 1 or s_dim < 1:
            raise ValueError("sm_dim and s_dim must be positive")
        self.sm_dim, self.s_dim, self.seed = sm_dim, s_dim, seed
        self.bins = bins or one_bin(offset=max(0, sm_dim - 3))
        if self.bins.offset + 3 > sm_dim and self.bins.count > 1:
            raise ValueError(f"motor bins at offset {self.bins.offset} need 3 motor dimensions in sm")
        self.cfg = cfg or MotivationConfig()
        if self.cfg.k < 1 or self.cfg.split_threshold < 2:
            raise ValueError("k must be >= 1 and split_threshold >= 2")
        self.progress = progress_for(self.cfg.progress)
        """the intrinsic reward r^l of a cell's history (signed LP or robust LP + bonus)."""
        # the variants, chosen once: what an error series is, what predicts, what a split hands on
        errors = self.cfg.errors
        self._loo_sample = errors.sample if isinstance(errors, LeaveOneOutErrors) else 0
        self._record = self._record_loo if self._loo_sample else self._record_arrival
        self._rows = {"leaf": _whole_leaf, "cell": self._cell_rows}[self.cfg.expert]
        self._hand_on = {"parent": _parents, "own": self._own, "held": self._held}[self.cfg.split_histories]
        self._limit = self.cfg.split_threshold + 1
        self._default = np.full(s_dim, 0.5)
        """prediction of an empty memory: the centre of the normalised space."""
        self.root = self._new_region(0, np.zeros(sm_dim), np.ones(sm_dim))
        self._by_id: dict[int, Region] = {0: self.root}
        self._next_id = 1
        self.steps = 0

    def _new_region(self, rid: int, lower: np.ndarray, upper: np.ndarray) -> Region:
        keep = self.progress.keep
        history = ErrorHistory(self.cfg.theta, self.cfg.tau, keep=keep)
        bins = [ErrorHistory(self.cfg.theta, self.cfg.tau, keep=keep) for _ in range(self.bins.count)]
        return Region(rid, lower, upper, history, bins, Memory(self.sm_dim, self.s_dim, limit=self._limit))

    # --- learning ------------------------------------------------------------------
    def leaf(self, sm: np.ndarray) -> Region:
        """The leaf region whose box holds the normalised ``sm`` (no checks: ``region_of`` checks)."""
        node = self.root
        while node.low is not None:  # float() compares exactly, as the split did
            node = node.low if float(sm[node.dim]) < node.value else node.high  # type: ignore[assignment]
        return node

    def predict(self, sm: Sequence[float] | np.ndarray) -> np.ndarray:
        """The expert's estimate of S for SM, learning nothing (test errors, benchmarks).
        ValueError for an SM of the wrong length, outside [0, 1] or not finite."""
        q = _unit(sm, self.sm_dim, "sm", np.float32)
        return self._predict(self.leaf(q).mem, q, self.bins.of(q) if self.bins.count > 1 else 0)

    def _predict(self, mem: Memory, q: np.ndarray, b: int) -> np.ndarray:
        """The leaf's expert at q (of motor bin b): from all its exemplars, or with ``expert =
        "cell"`` from those of bin b (all while the bin holds fewer than k)."""
        return predict(mem, q, self.cfg.k, self.cfg.distance_weighted, self._default, self._rows(mem, b))

    def _cell_rows(self, mem: Memory, b: int) -> np.ndarray | None:
        """``expert = "cell"``: the exemplars of motor bin b (None, the whole leaf, while it holds
        fewer than k)."""
        if self.bins.count == 1 or not mem.n:
            return None
        mine = np.flatnonzero(self._bins_of(mem) == b)
        return mine if len(mine) >= self.cfg.k else None

    def region_of(self, sm: Sequence[float] | np.ndarray) -> int:
        """The id of the leaf region a point of SM space falls in."""
        return self.leaf(np.asarray(sm, dtype=np.float64)).id

    def observe(self, sm: Sequence[float] | np.ndarray, s: Sequence[float] | np.ndarray) -> Observation:
        """Predict S from SM with the leaf's expert, record the error, then learn the exemplar.
        ValueError, learning nothing, for an SM or S of the wrong length, outside [0, 1] or not
        finite (the regions' boxes and the experts' distances are over the unit cube)."""
        q = _unit(sm, self.sm_dim, "sm", np.float32)
        target = _unit(s, self.s_dim, "s", np.float64)
        leaf = self.leaf(q)
        mem = leaf.mem
        b = self.bins.of(q) if self.bins.count > 1 else 0
        guess = self._predict(mem, q, b)
        diff = target - guess
        error = float(diff @ diff)
        mem.add(q, target, error)
        history = leaf.bins[b]
        self._record(leaf, b, error)
        self.steps += 1
        event = self._maybe_split(leaf)
        mean, lp = self.value(history)
        return Observation(leaf.id, error, mean, lp, event, b, history.seen)

    def _record_arrival(self, leaf: Region, b: int, error: float) -> None:
        """IAC's error series: the new exemplar's error as it arrived."""
        leaf.history.add(error)
        leaf.bins[b].add(error)

    def _record_loo(self, leaf: Region, b: int, error: float) -> None:
        """``[motivation.errors] kind = "loo"``: the expert's leave-one-out error after learning."""
        leaf.history.add(self._loo(leaf, None))
        leaf.mem.e[leaf.mem.n - 1] = value = self._loo(leaf, b)
        leaf.bins[b].add(value)

    def _loo(self, leaf: Region, b: int | None) -> float:
        """The mean leave-one-out error of the leaf's expert on up to ``sample`` of the
        exemplars of motor bin ``b`` in it (None: of any bin), evenly spaced in arrival order."""
        mem = leaf.mem
        rows = np.arange(mem.n)
        if b is not None:
            rows = rows[self._bins_of(mem) == b]
        m = self._loo_sample
        if len(rows) > m:
            rows = rows[np.linspace(0, len(rows) - 1, m).round().astype(int)]
        errors = loo_errors(mem, rows, self.cfg.k, self.cfg.distance_weighted, self._default)
        return float(errors.mean())

    def _bins_of(self, mem: Memory) -> np.ndarray:
        """The motor bin of each exemplar in a leaf's memory, in arrival order."""
        if self.bins.count == 1:
            return np.zeros(mem.n, dtype=int)
        o = self.bins.offset
        return self.bins.of_motor(mem.x[: mem.n, o : o + 3])

    def value(self, history: ErrorHistory) -> tuple[float, float]:
        """(mean error, r^l) of a cell: its measure of progress, or the value it holds."""
        return history.held if history.held is not None else self.progress(history)

    def _own_histories(self, leaf: Region) -> None:
        """``split_histories = "own"`` or ``"held"``: a new leaf's histories are the errors its own
        exemplars arrived with, in arrival order (per motor bin, and all of them)."""
        mem, keep = leaf.mem, self.progress.keep
        errors = mem.e[: mem.n]
        leaf.history = ErrorHistory(self.cfg.theta, self.cfg.tau, errors.tolist(), keep=keep)
        of = self._bins_of(mem)
        leaf.bins = [
            ErrorHistory(self.cfg.theta, self.cfg.tau, errors[of == b].tolist(), keep=keep)
            for b in range(self.bins.count)
        ]

    def _maybe_split(self, leaf: Region) -> Split | None:
        mem = leaf.mem
        if mem.n <= self.cfg.split_threshold or mem.n == leaf.uncuttable_at:
            return None
        x, y = mem.x[: mem.n], mem.y[: mem.n]
        if self.cfg.split_on_change:
            y = y - x[:, : self.s_dim]
        cut = best_cut(x, y, self.cfg.min_child_fraction)
        if cut is None:
            # No valid cut (all exemplars alike): stay one region, bounded in size.
            mem.drop_oldest()
            leaf.uncuttable_at = mem.n
            return None
        dim, value, _ = cut
        low, high = split(leaf, dim, value, self._next_id, self._limit)
        self._next_id += 2
        self._by_id[low.id], self._by_id[high.id] = low, high
        return self._hand_on(leaf, Split(parent=leaf.id, dim=dim, value=value, low=low.id, high=high.id))

    def _held(self, leaf: Region, split: Split) -> Split:
        """``split_histories = "held"``: each child's own histories, each cell worth its
        parent's value until tried again."""
        held = [self.value(h) for h in leaf.bins]
        low, high = self._by_id[split.low], self._by_id[split.high]
        for child in (low, high):
            self._own_histories(child)
            for h, v in zip(child.bins, held):
                h.held = v
        return self._with_values(split, low, high)

    def _own(self, leaf: Region, split: Split) -> Split:
        """``split_histories = "own"``: each child's own histories."""
        low, high = self._by_id[split.low], self._by_id[split.high]
        for child in (low, high):
            self._own_histories(child)
        return self._with_values(split, low, high)

    def _with_values(self, split: Split, low: Region, high: Region) -> Split:
        """The split with its children's values: action selection's mirror cannot rebuild
        them, so they ride along with it."""
        lo, hi = ([self.value(h) for h in c.bins] for c in (low, high))
        return dataclasses.replace(
            split,
            low_bin_lp=tuple(p for _, p in lo),
            low_bin_mean_error=tuple(e for e, _ in lo),
            low_bin_seen=tuple(h.seen for h in low.bins),
            high_bin_lp=tuple(p for _, p in hi),
            high_bin_mean_error=tuple(e for e, _ in hi),
            high_bin_seen=tuple(h.seen for h in high.bins),
        )

    # --- inspection ------------------------------------------------------------------
    def leaves(self) -> list[Region]:
        """Every leaf region (the tree's internal nodes are not regions any more)."""
        out, stack = [], [self.root]
        while stack:
            node = stack.pop()
            if node.is_leaf:
                out.append(node)
            else:
                stack.extend(node.children())
        return out

    def regions(self) -> list[RegionInfo]:
        """Leaf regions in id order: box, exemplar count, mean error and LP, also per motor bin."""
        out = []
        for r in sorted(self.leaves(), key=lambda r: r.id):
            mean, lp = self.value(r.history)
            per_bin = [self.value(h) for h in r.bins]
            out.append(
                RegionInfo(
                    id=r.id,
                    lower=tuple(r.lower.tolist()),
                    upper=tuple(r.upper.tolist()),
                    count=r.mem.n,
                    mean_error=mean,
                    lp=lp,
                    bin_mean_error=tuple(m for m, _ in per_bin),
                    bin_lp=tuple(p for _, p in per_bin),
                    bin_seen=tuple(h.seen for h in r.bins),
                )
            )
        return out

    def region(self, rid: int) -> Region:
        """The region with id ``rid``, leaf or not (KeyError for an id never given)."""
        return self._by_id[rid]

    @property
    def region_count(self) -> int:
        """Leaf regions now (1 before the first split, one more with every split)."""
        return (self._next_id + 1) // 2

    @property
    def exemplar_count(self) -> int:
        """Exemplars held in every leaf's memory together."""
        return sum(r.mem.n for r in self.leaves())

    def memory_bytes(self) -> int:
        """Bytes the leaves' exemplar memories hold (arrays only; the checkpoint is about this size)."""
        return sum(r.mem.nbytes() for r in self.leaves())

    # --- persistence -------------------------------------------------------------------
    def save(self, path: str | Path, meta: dict[str, Any] | None = None) -> None:
        """Write the whole state (tree, exemplars, histories, config) to one .npz file;
        ``meta`` (JSON) rides along for its owner (``read_meta``)."""
        nodes, arrays = [], {}
        errors, counts = bytearray(), []  # every history's kept errors, node by node, bins after
        stack = [self.root]
        while stack:
            r = stack.pop()
            for h in (r.history, *r.bins):
                errors += h.errors.tobytes()
                counts.append(len(h.errors))
            node = {
                "id": r.id,
                "dim": r.dim,
                "value": r.value,
                "seen": r.history.seen,
                "bin_seen": [h.seen for h in r.bins],
                "bin_held": [h.held for h in r.bins],
                "uncuttable_at": r.uncuttable_at,
                "low": r.low.id if r.low else -1,
                "high": r.high.id if r.high else -1,
            }
            arrays[f"lower_{r.id}"], arrays[f"upper_{r.id}"] = r.lower, r.upper
            if r.memory is not None:
                arrays[f"x_{r.id}"], arrays[f"y_{r.id}"] = r.memory.x[: r.memory.n], r.memory.y[: r.memory.n]
                arrays[f"e_{r.id}"] = r.memory.e[: r.memory.n]
            nodes.append(node)
            if not r.is_leaf:
                stack.extend(r.children())
        header = {
            "format": FORMAT,
            "version": VERSION,
            "sm_dim": self.sm_dim,
            "s_dim": self.s_dim,
            "seed": self.seed,
            "steps": self.steps,
            "next_id": self._next_id,
            "config": asdict(self.cfg),
            "bins": [self.bins.translational, self.bins.rotational, self.bins.gripper, self.bins.offset],
            "nodes": nodes,
            "meta": meta or {},
        }
        arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
        arrays["errors"] = np.frombuffer(bytes(errors), dtype=np.float64)
        arrays["error_counts"] = np.array(counts, dtype=np.int64)
        buf = io.BytesIO()
        # not compressed: deflating the exemplars took ~80% of a save (60 of 75 ms at 7,800
        # exemplars) for a file half as large, and a running set's loop waits for each save
        np.savez(buf, **arrays)  # type: ignore[arg-type]  # numpy stubs type **kwds as bool
        Path(path).write_bytes(buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> Learner:
        """Read a state written by ``save``; a corrupt or foreign file raises LearnerFileError."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(bytes(data["header"]).decode())
                if header.get("format") != FORMAT:
                    raise LearnerFileError(f"{path}: not a curiobot learner file")
                if header.get("version") not in READS:
                    why = "; version 1 had no motor bins" if header.get("version") == 1 else ""
                    raise LearnerFileError(
                        f"{path}: learner file version {header.get('version')} (this curiobot reads"
                        f" {' and '.join(map(str, READS))}{why})"
                    )
                return cls._from_state(header, {k: data[k] for k in data.files})
        except LearnerFileError:
            raise
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
            raise LearnerFileError(f"{path}: cannot read learner state ({type(exc).__name__}: {exc})") from None

    @staticmethod
    def read_meta(path: str | Path) -> dict[str, Any]:
        """The ``meta`` saved with a learner file ({} if none); LearnerFileError if unreadable."""
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                meta: dict[str, Any] = json.loads(bytes(data["header"]).decode()).get("meta", {})
                return meta
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
            raise LearnerFileError(f"{path}: cannot read learner state ({type(exc).__name__}: {exc})") from None

    @classmethod
    def _from_state(cls, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> Learner:
        bins = MotorBins(*header["bins"])
        cfg = from_dict(MotivationConfig, header["config"], "[motivation] of the learner file")
        self = cls(header["sm_dim"], header["s_dim"], cfg, header["seed"], bins)
        self.steps, self._next_id = header["steps"], header["next_id"]
        regions: dict[int, Region] = {}
        kept = _kept_errors(header, arrays)
        for node in header["nodes"]:
            rid = node["id"]
            errors, bin_errors = next(kept)
            r = Region(
                rid,
                arrays[f"lower_{rid}"].copy(),
                arrays[f"upper_{rid}"].copy(),
                ErrorHistory(self.cfg.theta, self.cfg.tau, errors, node["seen"], self.progress.keep),
                [
                    ErrorHistory(self.cfg.theta, self.cfg.tau, e, n, self.progress.keep)
                    for e, n in zip(bin_errors, node["bin_seen"])
                ],
                dim=node["dim"],
                value=node["value"],
                uncuttable_at=node["uncuttable_at"],
            )
            for h, held in zip(r.bins, node.get("bin_held") or ()):
                h.held = (float(held[0]), float(held[1])) if held is not None else None
            if f"x_{rid}" in arrays:
                # (a file from before the arrival errors were kept has none: they load as 0,
                # which only "own"/"held" histories of later splits would read)
                r.memory = Memory.from_arrays(
                    arrays[f"x_{rid}"], arrays[f"y_{rid}"], limit=self._limit, e=arrays.get(f"e_{rid}")
                )
            regions[rid] = r
        for node in header["nodes"]:
            if node["low"] >= 0:
                regions[node["id"]].low, regions[node["id"]].high = regions[node["low"]], regions[node["high"]]
        self.root, self._by_id = regions[0], regions
        return self


def _kept_errors(header: dict[str, Any], arrays: dict[str, np.ndarray]) -> Iterator[tuple[Any, list[Any]]]:
    """Each node's (errors, [errors of each bin]) in the header's order: from the JSON of a
    version 2 file, or cut from the one array of version 3 (as bytes, which ErrorHistory's
    array of doubles takes as they are)."""
    if header["version"] == 2:
        for node in header["nodes"]:
            yield node["errors"], node["bin_errors"]
        return
    flat, counts = arrays["errors"], arrays["error_counts"]
    ends = np.cumsum(counts)
    histories = sum(1 + len(node["bin_seen"]) for node in header["nodes"])
    if len(counts) != histories or counts.min(initial=0) < 0 or int(ends[-1]) != len(flat):
        raise ValueError("the error histories do not match the tree")
    pieces = iter(np.split(flat, ends[:-1]))
    for node in header["nodes"]:
        cut = [next(pieces).tobytes() for _ in range(1 + len(node["bin_seen"]))]
        yield cut[0], cut[1:]


def _unit(values: Sequence[float] | np.ndarray, dim: int, name: str, dtype: type[np.floating[Any]]) -> np.ndarray:
    """``values`` as a vector of ``dim`` numbers in [0, 1]; ValueError naming what is wrong."""
    v = np.asarray(values, dtype=dtype)
    if v.shape != (dim,):
        raise ValueError(f"{name} must hold {dim} values, not {v.size} (shape {v.shape})")
    # one comparison pass for the common case; the reason only when it fails
    if not (v.min() >= 0.0 and v.max() <= 1.0):
        bad = int(np.flatnonzero(~((v >= 0.0) & (v <= 1.0)))[0])
        value = float(v[bad])
        what = "is not a finite number" if not np.isfinite(value) else "is outside [0, 1] (normalise it first)"
        raise ValueError(f"{name}[{bad}] = {value} {what}")
    return v


def _whole_leaf(mem: Memory, b: int) -> None:
    """``expert = "leaf"``: every exemplar of the leaf predicts (IAC's expert)."""
    return None


def _parents(leaf: Region, split: Split) -> Split:
    """``split_histories = "parent"``: the children keep copies of the parent's histories
    (``regions.split`` made them), so LP runs on across a split (IAC as published)."""
    return split
