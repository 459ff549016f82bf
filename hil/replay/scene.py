"""The Foxglove channels of a replay's output: what the replayed firmware said, drawn as ``hil run`` draws
it (/pose/estimate, /scene/wheels, /scene/beams of the ranges fed, the static arena, robot and path).

A replay has no plant, so no /tf or /pose/true: the plant's poses are the source recording's. The scene's
geometry comes from the source session's scenario and profile (hil.session metadata)."""

from __future__ import annotations


def scene_geometry(session: dict[str, str]):
    """SceneGeometry of the source session's world, or None when the metadata does not say enough."""
    from plant.world import World, WorldConfig

    from ..record.foxglove import SceneGeometry

    try:
        duration = session.get("duration_s")
        world = World(WorldConfig(scenario=session["scenario"], profile=session.get("profile") or "paper",
                                  duration_s=float(duration) if duration not in (None, "", "None") else None))
        world.reset()
        return SceneGeometry.from_world(world)
    except Exception:  # an older or foreign recording: its replay goes without the scene
        return None


class ReplayScene:
    """A FoxgloveScene started where the session's was: at the first control step's frame (its static
    channels stamped with that time, as ``hil run`` stamps them)."""

    def __init__(self, scene, geometry):
        self.scene, self.geometry = scene, geometry
        self.started = False

    def tx(self, msg, log_ns: int) -> None:
        if not self.started and msg.get_type() in ("HIL_RANGES", "HIL_SENSOR_FRAME"):
            self.scene.start(self.geometry, log_ns // 1_000_000 * 1_000_000)   # control starts on a whole ms
            self.started = True
        self.scene.tx(msg, log_ns)

    def rx(self, msg, log_ns: int) -> None:
        self.scene.rx(msg, log_ns)          # the estimate from the first telemetry on, as in the session


def replay_scene(session: dict[str, str] | None, recorder) -> ReplayScene | None:
    """The Foxglove channels of a replay written to ``recorder``, or None."""
    from ..record.foxglove import FoxgloveScene, recorder_sink

    geometry = scene_geometry(session) if isinstance(session, dict) else None
    if geometry is None:
        return None
    return ReplayScene(FoxgloveScene([recorder_sink(recorder)]), geometry)
