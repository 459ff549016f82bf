"""The Foxglove layout shipped with the rig, built with Foxglove's own layout types (foxglove-sdk), written
as the app's exported layout data (what Layouts > Import from file reads) or in the SDK's own form.

Left: a 3D panel in the world frame with the arena, the robot, the desired path, the true and
estimated poses, the ultrasonic beams and the wheel commands. Right: plots of position and
heading error, wheel torques, Lambda_hat and step cycles; below them the event log (/events).
Every topic it names is one a recording of ``hil run --record`` holds (``layout_topics``).
"""

from __future__ import annotations

import json

from .foxglove import (PATH_DESIRED, POSE_ERROR, POSE_ESTIMATE, POSE_TRUE, SCENE_ARENA, SCENE_BEAMS,
                       SCENE_ROBOT, SCENE_WHEELS, TF, WORLD)

ACTUATOR = "/mavlink/rx/HIL_ACTUATOR"
TELEMETRY = "/mavlink/rx/HIL_TELEMETRY"
EVENTS = "/events"


def _plot(fl, title: str, series: list[tuple[str, str]]):
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=value, label=label, timestamp_method="receiveTime") for value, label in series],
        show_legend=True))


def build_layout():
    """The layout as a foxglove.layouts.Layout."""
    import foxglove.layouts as fl

    topics = {t: fl.BaseRendererSceneUpdateTopicSettings(visible=True)
              for t in (SCENE_ARENA, SCENE_ROBOT, SCENE_BEAMS, SCENE_WHEELS)}
    topics[PATH_DESIRED] = fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.02)
    topics[POSE_TRUE] = fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#2a6fdb")
    topics[POSE_ESTIMATE] = fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#f39c12")
    scene = fl.ThreeDeePanel(title="arena, robot, path and beams",
                             config=fl.ThreeDeeConfig(follow_tf=WORLD, topics=topics))
    wheels = ("FL", "FR", "RL", "RR")
    plots = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=1, content=_plot(fl, "position and heading error (m, rad)", [
            (f"{POSE_ERROR}.position", "position error (m)"), (f"{POSE_ERROR}.heading", "heading error (rad)")])),
        fl.SplitItem(proportion=1, content=_plot(fl, "wheel torques (N.m)", [
            (f"{ACTUATOR}.torque[{i}]", w) for i, w in enumerate(wheels)])),
        fl.SplitItem(proportion=1, content=_plot(fl, "Lambda_hat", [
            (f"{TELEMETRY}.lambda_hat[{i}]", n) for i, n in enumerate(("m_p", "m_p l", "I_p + 2 m_p l^2"))])),
        fl.SplitItem(proportion=1, content=_plot(fl, "step cycles", [(f"{ACTUATOR}.step_cycles", "step_cycles")])),
        fl.SplitItem(proportion=1, content=fl.LogPanel(title="events", config=fl.LogConfig(topic_to_render=EVENTS))),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=scene), fl.SplitItem(proportion=2, content=plots)]))


#: The SDK's panel kinds as the Foxglove app names them in a layout's panel ids (Log: the legacy RosOut name).
APP_PANEL_TYPES = {"ThreeDee": "3D", "Plot": "Plot", "Log": "RosOut"}
TITLE_KEY = "foxglovePanelTitle"          # where the app keeps a panel's title in its config


def layout_data(sdk: dict) -> dict:
    """The SDK's layout (``version`` + ``content``) as the app's exported layout data (LayoutData of
    Foxglove's studio-base: ``configById``, the ``layout`` mosaic tree, ``globalVariables``, ``userNodes``,
    ``playbackConfig``), what Layouts > Import from file reads."""
    config_by_id: dict[str, dict] = {}

    def panel(content: dict) -> str:
        kind = APP_PANEL_TYPES[content["panelType"]]
        pid = f"{kind}!hil{len(config_by_id) + 1}"
        cfg = dict(content.get("config") or {})
        if kind == "Plot":
            cfg["paths"] = [{**path, "enabled": True} for path in cfg.get("paths", [])]
            cfg.setdefault("xAxisVal", "timestamp")
        elif kind == "RosOut":
            cfg = {"searchTerms": [], "minLogLevel": 1, **cfg}
        if content.get("title"):
            cfg[TITLE_KEY] = content["title"]
        config_by_id[pid] = cfg
        return pid

    def node(content: dict):
        if content["type"] == "panel":
            return panel(content)
        return split(content["direction"], content["items"])

    def split(direction: str, items: list):
        if len(items) == 1:
            return node(items[0]["content"])
        total = sum(float(i.get("proportion", 1)) for i in items)
        first = float(items[0].get("proportion", 1))
        return {"direction": direction, "first": node(items[0]["content"]),
                "second": split(direction, items[1:]), "splitPercentage": round(100.0 * first / total, 4)}

    tree = node(sdk["content"])
    return {"configById": config_by_id, "layout": tree, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}}


def layout_json(fmt: str = "app") -> str:
    """The layout as the JSON file Foxglove imports (``app``: Layouts > Import from file; ``sdk``: the SDK's
    own notebook form), indented for people who read it."""
    sdk = json.loads(build_layout().to_json())
    return json.dumps(layout_data(sdk) if fmt == "app" else sdk, indent=2) + "\n"


def layout_topics(layout: dict) -> set[str]:
    """Every topic a layout's panels name (3D topics, plot and log paths)."""
    found: set[str] = set()
    if "configById" in layout:                 # the app's layout data: every panel's config by its id
        layout = {"content": [{"type": "panel", "config": cfg} for cfg in layout["configById"].values()]}

    def walk(node):
        if isinstance(node, dict):
            cfg = node.get("config") if node.get("type") == "panel" else None
            if isinstance(cfg, dict):
                found.update(cfg.get("topics", {}) or {})
                for series in cfg.get("paths", []) or []:
                    found.add(series["value"].split(".")[0])
                if cfg.get("topicToRender"):
                    found.add(cfg["topicToRender"])
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)
    walk(layout)
    return found


__all__ = ["APP_PANEL_TYPES", "build_layout", "layout_data", "layout_json", "layout_topics", "TF"]
