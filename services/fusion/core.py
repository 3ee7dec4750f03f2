"""The fusion core: ``on_raw(raw) -> [percept]``, normalising and naming what the world reports."""

from __future__ import annotations

from curiobot.shared.config import FusionConfig
from curiobot.shared.events import goal_reached
from curiobot.shared.messages import Percept, Raw
from curiobot.shared.steps import Answers

_PRIORITY = ("wall", "obstacle", "goal")
"""what a collision is 'with' when several things touch: the goal only if alone."""


class FusionCore:
    def __init__(self, cfg: FusionConfig) -> None:
        self.cfg = cfg
        w = cfg.world
        self._sonar_scale = 1.0 / w.sonar_range
        self._fid = w.fiducial_range
        self._area = float(w.blob_image_width * w.blob_image_height)
        self._width = float(w.blob_image_width)
        self.reset()

    def reset(self) -> None:
        self.answers: Answers[Percept] = Answers()
        """the last raw fused and its percept (``shared/steps.py``)."""

    def on_raw(self, raw: Raw) -> list[Percept]:
        if raw.t == 0 and self.answers.t > 0:
            self.reset()  # step 0 after later ones: a new episode (the world was reset)
        if self.answers.answered(raw.t):
            return self.answers.again(raw.t)  # a re-published raw(t): repeat the answer; older: stale
        return self.answers.said(raw.t, [self.fuse(raw)])

    def fuse(self, raw: Raw) -> Percept:
        k = self._sonar_scale
        s = [min(1.0, max(0.0, r * k)) for r in raw.sonar]
        s.extend(1.0 if b else 0.0 for b in raw.bumpers)
        inner, outer = raw.beams
        s.append(1.0 if inner else 0.5 if outer else 0.0)
        s.append(min(1.0, max(0.0, raw.gripper)))
        if raw.fiducials:
            f = raw.fiducials[0]
            fx, fy, seen = f.x, f.y, True
            s.append(min(1.0, max(0.0, fx / self._fid)))
            s.append(min(1.0, max(0.0, (fy + self._fid) / (2 * self._fid))))
        else:
            fx, fy, seen = 0.0, 0.0, False
            s.extend((1.0, 0.5))
        if raw.blobs:
            b = raw.blobs[0]
            s.append(min(1.0, b.area / self._area))
            s.append(min(1.0, max(0.0, b.x / self._width)))
        else:
            s.extend((0.0, 0.5))
        collision = raw.stall or any(raw.bumpers)
        with_what = next((k for k in _PRIORITY if k in raw.contacts), "wall") if collision else ""
        reached = goal_reached(raw, self.cfg.goal_event)
        return Percept(
            t=raw.t,
            s=tuple(s),
            collision=collision,
            collided_with=with_what,
            grip=raw.gripped,
            fiducial_seen=seen,
            fiducial_x=fx,
            fiducial_y=fy,
            goal_reached=reached,
        )
