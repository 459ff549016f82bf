"""Foxglove-native channels of a session: poses, desired path, arena, ultrasonic beams, wheel commands.

Written beside the hil channels (never instead), as JSON with Foxglove's own schemas (see
``foxglove_schemas``) so Foxglove's 3D panel draws the run. Frames (REP 103, as Foxglove):
``world`` is the arena's fixed frame (x, y on the floor, z up, metres); ``body`` is the robot's
true pose in it (x forward, y left), published as a foxglove.FrameTransform world->body on /tf.
Angles are quaternions about z; time stamps are the session's link time as {sec, nsec}.

Per-step payloads come from fixed byte templates filled with %-formatting (the field lists are
built once), so recording costs a few microseconds a message on the control loop's thread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from .channels import JSON_ENCODING, ChannelSpec
from .foxglove_schemas import json_schema

WORLD, BODY = "world", "body"
_TIME_FIELD = {"type": "object", "title": "time",
               "properties": {"sec": {"type": "integer", "minimum": 0},
                              "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}


def _spec(topic: str, schema: str, what: str) -> ChannelSpec:
    return ChannelSpec(topic, JSON_ENCODING, schema, json_schema(schema), what,
                       {"frames": f"{WORLD} (arena, fixed), {BODY} (robot, true pose)"})


TF = "/tf"
POSE_TRUE = "/pose/true"
POSE_ESTIMATE = "/pose/estimate"
PATH_DESIRED = "/path/desired"
SCENE_ARENA = "/scene/arena"
SCENE_ROBOT = "/scene/robot"
SCENE_BEAMS = "/scene/beams"
SCENE_WHEELS = "/scene/wheels"
POSE_ERROR = "/pose/error"
#: Every channel this module writes: derived views of the session for Foxglove, never inputs of check/replay.
#: Written once at the start (a live viewer that joins later is handed the last one).
STATIC_TOPICS = (PATH_DESIRED, SCENE_ARENA, SCENE_ROBOT)
TOPICS = (TF, POSE_TRUE, POSE_ESTIMATE, PATH_DESIRED, SCENE_ARENA, SCENE_ROBOT, SCENE_BEAMS, SCENE_WHEELS, POSE_ERROR)

POSE_ERROR_SCHEMA = {
    "title": "hil.PoseError",
    "description": "True pose minus desired pose at one step, in world (the layout's error plots).",
    "type": "object",
    "properties": {
        "timestamp": _TIME_FIELD,
        "x": {"type": "number", "description": "x error (m)"},
        "y": {"type": "number", "description": "y error (m)"},
        "position": {"type": "number", "description": "distance from the desired position (m)"},
        "heading": {"type": "number", "description": "heading error wrapped to [-pi, pi] (rad)"},
    },
    "required": ["timestamp", "x", "y", "position", "heading"],
}


def foxglove_channels() -> dict[str, ChannelSpec]:
    """The Foxglove channels by topic (their schemas built from Foxglove's definitions)."""
    specs = (
        _spec(TF, "foxglove.FrameTransform", "true pose as the transform world -> body"),
        _spec(POSE_TRUE, "foxglove.PoseInFrame", "plant's true pose in world"),
        _spec(POSE_ESTIMATE, "foxglove.PoseInFrame", "firmware's estimated pose in world (HIL_TELEMETRY.est_pos)"),
        _spec(PATH_DESIRED, "foxglove.PosesInFrame", "desired trajectory in world, written once"),
        _spec(SCENE_ARENA, "foxglove.SceneUpdate", "arena walls in world, written once"),
        _spec(SCENE_ROBOT, "foxglove.SceneUpdate", "robot body in body, written once"),
        _spec(SCENE_BEAMS, "foxglove.SceneUpdate", "six ultrasonic cones in body, cut at the measured range (HIL_RANGES)"),
        _spec(SCENE_WHEELS, "foxglove.SceneUpdate", "wheel torque commands as arrows in body (HIL_ACTUATOR.torque)"),
        ChannelSpec(POSE_ERROR, JSON_ENCODING, "hil.PoseError", POSE_ERROR_SCHEMA, "true minus desired pose"),
    )
    return {s.topic: s for s in specs}


def _ts(log_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(log_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _quat(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": x, "y": y, "z": z}, "orientation": _quat(yaw)}


def _color(r, g, b, a=1.0):
    return {"r": r, "g": g, "b": b, "a": a}


def _entity(log_ns: int, frame: str, eid: str, *, locked: bool = False, **prims) -> dict[str, Any]:
    out = {"timestamp": _ts(log_ns), "frame_id": frame, "id": eid, "lifetime": {"sec": 0, "nsec": 0},
           "frame_locked": locked, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        out[kind] = prims.get(kind, [])
    return out


def _line(points, color, thickness=0.01, kind=1) -> dict[str, Any]:
    """A foxglove.LinePrimitive (kind 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST) in its entity's frame."""
    return {"type": kind, "pose": _pose(0.0, 0.0, 0.0), "thickness": thickness, "scale_invariant": False,
            "points": [{"x": x, "y": y, "z": z} for x, y, z in points], "color": color, "colors": [],
            "indices": []}


def dumps(payload: dict[str, Any]) -> bytes:
    import json

    return json.dumps(payload, separators=(",", ":")).encode()


_F, _D = "\x01F", "\x01D"      # placeholders for a float and an int in a payload made into a template


def template(payload: dict[str, Any]) -> str:
    """A %-format string of ``payload``'s compact JSON with each _F / _D placeholder a %r / %d slot."""
    text = dumps(payload).decode().replace("%", "%%")
    return text.replace('"\\u0001F"', "%r").replace('"\\u0001D"', "%d")


# per-step templates: %-formatting of a fixed byte string is the cheapest JSON encoder at hand
_TF_T = ('{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"world","child_frame_id":"body",'
         '"translation":{"x":%.17g,"y":%.17g,"z":0.0},"rotation":{"x":0.0,"y":0.0,"z":%.17g,"w":%.17g}}')
_ERR_T = '{"timestamp":{"sec":%d,"nsec":%d},"x":%.17g,"y":%.17g,"position":%.17g,"heading":%.17g}'
_POSE_T = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"world","pose":{"position":{"x":%.17g,"y":%.17g,'
           '"z":0.0},"orientation":{"x":0.0,"y":0.0,"z":%.17g,"w":%.17g}}}')


@dataclass(frozen=True)
class SceneGeometry:
    """What does not change in a session: arena walls, ranger mounts, body size, desired path."""

    arena: tuple | None                  # (xmin, ymin, xmax, ymax) or None
    ranger_x: tuple
    ranger_y: tuple
    ranger_bearing: tuple
    cone_deg: float
    range_max_m: float
    no_echo: int
    path: tuple                          # ((x, y, theta), ...) desired poses
    body_size: tuple = (0.8, 0.39)       # length x width (m), the ranger mounts' extent
    wheels: tuple = ((0.25, 0.22), (0.25, -0.22), (-0.25, 0.22), (-0.25, -0.22))   # FL FR RL RR, schematic

    @classmethod
    def from_world(cls, world, path_step_s: float = 0.1) -> "SceneGeometry":
        """The geometry of a plant.world.World (its scenario, constants and trajectory)."""
        c = world.constants
        end = world.n_steps * world.dt
        n = max(1, int(end / path_step_s))
        path = tuple(tuple(float(v) for v in world.desired(min(end, i * path_step_s))[0]) for i in range(n + 1))
        return cls(world.scenario.arena, tuple(c.RANGER_X), tuple(c.RANGER_Y), tuple(c.RANGER_BEARING),
                   float(c.RANGER_CONE_DEG), c.RANGE_MAX_MM / 1000.0, int(c.RANGE_NO_ECHO), path)


_ECHO, _NO_ECHO = (0.1, 0.8, 0.2, 0.8), (0.9, 0.2, 0.2, 0.4)       # beam colours
_FORWARD, _BACKWARD = (1.0, 0.6, 0.0), (0.6, 0.2, 1.0)               # wheel arrow colours
Sink = Callable[[ChannelSpec, bytes, int], None]


class FoxgloveScene:
    """Turns the session's truth, telemetry, ranges and torques into Foxglove messages for ``sinks``.

    A sink is called as ``sink(spec, json_bytes, log_ns)`` (the recorder, the live server)."""

    def __init__(self, sinks: Sequence[Sink]):
        self.sinks = list(sinks)
        self.specs = foxglove_channels()
        self.geometry: SceneGeometry | None = None
        self.messages = 0
        self._s = self.specs

    def _emit(self, topic: str, data: bytes, log_ns: int) -> None:
        spec = self._s[topic]
        for sink in self.sinks:
            sink(spec, data, log_ns)
        self.messages += 1

    # ---- once per session ---------------------------------------------------------------
    def start(self, geometry: SceneGeometry, log_ns: int) -> None:
        """Write the static channels: desired path, arena walls, robot body."""
        self.geometry = g = geometry
        self._beam_t, self._beam_dirs = self._beam_template(g)
        self._wheel_t = self._wheel_template(g)
        ts = _ts(log_ns)
        self._emit(PATH_DESIRED, dumps({"timestamp": ts, "frame_id": WORLD,
                                        "poses": [_pose(x, y, th) for x, y, th in g.path]}), log_ns)
        walls = []
        if g.arena is not None:
            x0, y0, x1, y1 = g.arena
            walls.append(_line([(x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0)],
                               _color(0.6, 0.6, 0.6), 0.05))
            walls += [_line([(x0, y0, 0.3), (x1, y0, 0.3), (x1, y1, 0.3), (x0, y1, 0.3)], _color(0.6, 0.6, 0.6), 0.02)]
        self._emit(SCENE_ARENA, dumps({"deletions": [], "entities": [_entity(log_ns, WORLD, "arena", lines=walls)]}),
                   log_ns)
        length, width = g.body_size
        body = {"pose": _pose(0.0, 0.0, 0.0, 0.05), "size": {"x": length, "y": width, "z": 0.1},
                "color": _color(0.2, 0.4, 0.8, 0.7)}
        nose = {"pose": _pose(0.0, 0.0, 0.0, 0.11), "shaft_length": length * 0.35, "shaft_diameter": 0.03,
                "head_length": 0.08, "head_diameter": 0.08, "color": _color(1.0, 1.0, 1.0)}
        self._emit(SCENE_ROBOT, dumps({"deletions": [], "entities": [
            _entity(log_ns, BODY, "robot", locked=True, cubes=[body], arrows=[nose])]}), log_ns)

    # ---- per step -------------------------------------------------------------------------
    def truth(self, pose: Sequence[float], log_ns: int, desired: Sequence[float] | None = None) -> None:
        """The plant's true pose (x, y, theta) at log_ns: /tf world->body and /pose/true; with the
        desired pose at the same instant, /pose/error too."""
        x, y, th = pose[0], pose[1], pose[2]
        sec, nsec = divmod(log_ns, 1_000_000_000)
        qz, qw = math.sin(th / 2.0), math.cos(th / 2.0)
        self._emit(TF, (_TF_T % (sec, nsec, x, y, qz, qw)).encode(), log_ns)
        self._emit(POSE_TRUE, (_POSE_T % (sec, nsec, x, y, qz, qw)).encode(), log_ns)
        if desired is not None:
            ex, ey, eth = x - desired[0], y - desired[1], th - desired[2]
            eth = math.atan2(math.sin(eth), math.cos(eth))
            self._emit(POSE_ERROR, (_ERR_T % (sec, nsec, ex, ey, math.hypot(ex, ey), eth)).encode(), log_ns)

    def estimate(self, est_pos: Sequence[float], log_ns: int) -> None:
        """The firmware's estimated pose (HIL_TELEMETRY.est_pos) on /pose/estimate."""
        x, y, th = float(est_pos[0]), float(est_pos[1]), float(est_pos[2])
        sec, nsec = divmod(log_ns, 1_000_000_000)
        self._emit(POSE_ESTIMATE, (_POSE_T % (sec, nsec, x, y, math.sin(th / 2.0), math.cos(th / 2.0))).encode(),
                   log_ns)

    @staticmethod
    def _beam_template(g: SceneGeometry):
        """The /scene/beams payload as a template: per ranger r, g, b, a, then 6 points (x, y)."""
        half = math.radians(g.cone_deg) / 2.0
        dirs, lines = [], []
        for mx, my, b in zip(g.ranger_x, g.ranger_y, g.ranger_bearing):
            rays = [(math.cos(b - half + k * half / 2.0), math.sin(b - half + k * half / 2.0)) for k in range(5)]
            dirs.append((mx, my, rays))
            pts = [{"x": _F, "y": _F, "z": 0.1} for _ in range(6)]
            lines.append({"type": 0, "pose": _pose(0.0, 0.0, 0.0), "thickness": 0.01, "scale_invariant": False,
                          "points": pts, "color": {"r": _F, "g": _F, "b": _F, "a": _F}, "colors": [],
                          "indices": []})
        ent = _entity(0, BODY, "beams", locked=True, lines=lines)
        ent["timestamp"] = {"sec": _D, "nsec": _D}
        return template({"deletions": [], "entities": [ent]}), dirs

    @staticmethod
    def _wheel_template(g: SceneGeometry) -> str:
        """The /scene/wheels payload as a template: per wheel z, w of the arrow, shaft length, r, g, b."""
        arrows = [{"pose": {"position": {"x": wx, "y": wy, "z": 0.12},
                            "orientation": {"x": 0.0, "y": 0.0, "z": _F, "w": _F}},
                   "shaft_length": _F, "shaft_diameter": 0.02, "head_length": 0.04, "head_diameter": 0.05,
                   "color": {"r": _F, "g": _F, "b": _F, "a": 1.0}} for wx, wy in g.wheels]
        ent = _entity(0, BODY, "wheels", locked=True, arrows=arrows)
        ent["timestamp"] = {"sec": _D, "nsec": _D}
        return template({"deletions": [], "entities": [ent]})

    def ranges(self, range_mm: Sequence[int], log_ns: int) -> None:
        """Six cones in body, each cut at its measured range (HIL_RANGES.range_mm; no echo: full length, red)."""
        g = self.geometry
        if g is None:
            return
        values: list = list(divmod(log_ns, 1_000_000_000))
        for (mx, my, rays), mm in zip(self._beam_dirs, range_mm):
            echo = int(mm) != g.no_echo
            r = int(mm) / 1000.0 if echo else g.range_max_m
            values += (mx, my)
            for cx, cy in rays:
                values += (mx + r * cx, my + r * cy)
            values += _ECHO if echo else _NO_ECHO
        self._emit(SCENE_BEAMS, (self._beam_t % tuple(values)).encode(), log_ns)

    def torques(self, torque: Sequence[float], log_ns: int, scale_m_per_nm: float = 0.5) -> None:
        """Wheel commands (HIL_ACTUATOR.torque, N.m) as arrows along body x at the wheels (backwards: purple)."""
        if self.geometry is None:
            return
        values: list = list(divmod(log_ns, 1_000_000_000))
        for t in torque:
            t = float(t)
            values += (0.0, 1.0) if t >= 0 else (1.0, 6.123233995736766e-17)     # yaw 0 or pi
            values.append(max(1e-3, abs(t) * scale_m_per_nm))
            values += _FORWARD if t >= 0 else _BACKWARD
        self._emit(SCENE_WHEELS, (self._wheel_t % tuple(values)).encode(), log_ns)

    # ---- decoded MAVLink, by message name and field name ----------------------------------------
    def rx(self, msg, log_ns: int) -> None:
        """A firmware->rig message: HIL_TELEMETRY feeds the estimate, HIL_ACTUATOR the wheels."""
        name = msg.get_type()
        if name == "HIL_TELEMETRY":
            self.estimate(msg.est_pos, log_ns)
        elif name == "HIL_ACTUATOR" and not msg.status & 2:     # 2: LINK_LOSS, the motors are at zero
            self.torques(msg.torque, log_ns)

    def tx(self, msg, log_ns: int) -> None:
        """A rig->firmware message: HIL_RANGES feeds the beams."""
        if msg.get_type() == "HIL_RANGES":
            self.ranges(msg.range_mm, log_ns)


def recorder_sink(recorder) -> Sink:
    """A sink writing to a hil.record.Recorder: channels registered on first use, bytes as given."""
    return recorder.write
