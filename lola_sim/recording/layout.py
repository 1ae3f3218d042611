"""The Rerun recording's layout: entity paths, series styles, the robot's primitive shapes and the blueprint.

Entity tree (one timeline, ``sim_time``, a duration in seconds):

* ``world/floor``, ``world/terrain/<box>``: static boxes.
* ``world/robot/<body>``: a ``Transform3D`` per body over time (world pose, decimated); its static child
  entities ``boxes``, ``capsules``, ``cylinders``, ``spheres`` hold the body's visual geoms (MJCF group 2)
  in the body frame.
* ``world/footsteps`` (sole boxes at every foothold known so far), ``world/plan/com`` and
  ``world/plan/feet/<side>`` (planned paths of the horizon), logged once per planning cycle;
  ``world/com/{measured,planned}``: points.
* ``joints/<joint>/{measured,planned,planned_2d,lower,upper,soft_lower,soft_upper}``: scalars [rad].
* ``torso_height/{measured,planned,z_min,z_max}``: z_b [m]; ``z_min``/``z_max`` from the 2-D model.
* ``com/{x,y,z}/{measured,planned}``, ``zmp/{x,y}/{measured,planned}`` [m];
  ``forces/<side>/{fx,fy,fz}`` [N], ``torques/<side>/{tx,ty,tz}`` [N m] at the sole site, world frame.
* ``result``: the run's summary table (Markdown), written at the end.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from planners.frames import quat_wxyz_to_xyzw, rot_z
from planners.robot import LEG_JOINTS, SIDES, RobotDescription
from planners.terrain import Terrain

TIMELINE = "sim_time"

#: Series under ``joints/<joint>/`` and their colours (RGB).
JOINT_SERIES = {
    "measured": (31, 119, 180),
    "planned": (255, 127, 14),
    "planned_2d": (44, 160, 44),
    "lower": (214, 39, 40),
    "upper": (214, 39, 40),
    "soft_lower": (247, 182, 210),
    "soft_upper": (247, 182, 210),
}
TORSO_SERIES = {
    "measured": (31, 119, 180),
    "planned": (255, 127, 14),
    "z_min": (214, 39, 40),
    "z_max": (148, 103, 189),
}
SIDE_COLORS = {"left": (31, 119, 180), "right": (214, 39, 40)}
VISUAL_GROUP = 2
"""MJCF geom group of the visual geoms (models/lola/lola.xml, class ``visual``)."""


def series_styles(joint_names: tuple[str, ...]) -> dict[str, rr.SeriesLines]:
    """Static line styles (name, colour) of every scalar series, by entity path."""
    styles: dict[str, rr.SeriesLines] = {}
    for joint in joint_names:
        for series, color in JOINT_SERIES.items():
            styles[f"joints/{joint}/{series}"] = rr.SeriesLines(names=series, colors=color)
    for series, color in TORSO_SERIES.items():
        styles[f"torso_height/{series}"] = rr.SeriesLines(names=series, colors=color)
    for axis in "xyz":
        for series, color in (("measured", (31, 119, 180)), ("planned", (255, 127, 14))):
            styles[f"com/{axis}/{series}"] = rr.SeriesLines(names=f"CoM {axis} {series}", colors=color)
            if axis != "z":
                styles[f"zmp/{axis}/{series}"] = rr.SeriesLines(
                    names=f"ZMP {axis} {series}",
                    colors=(44, 160, 44) if series == "measured" else (148, 103, 189),
                )
    for side in SIDES:
        for comp in ("fx", "fy", "fz", "tx", "ty", "tz"):
            group = "forces" if comp.startswith("f") else "torques"
            styles[f"{group}/{side}/{comp}"] = rr.SeriesLines(
                names=f"{side} {comp}", colors=SIDE_COLORS[side]
            )
    return styles


def _rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    mat = int(model.geom_matid[geom])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]
    return (np.clip(rgba, 0.0, 1.0) * 255).astype(np.uint8)


def body_name(model: mujoco.MjModel, body: int) -> str:
    return model.body(body).name or f"body_{body}"


def body_shapes(model: mujoco.MjModel, body: int) -> dict[str, rr.AsComponents]:
    """The visual geoms of ``body`` as Rerun primitives in the body frame, by child entity name."""
    geoms = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_group[g] == VISUAL_GROUP
    ]
    kinds: dict[str, list[int]] = {"boxes": [], "capsules": [], "cylinders": [], "spheres": []}
    by_type = {
        mujoco.mjtGeom.mjGEOM_BOX: "boxes",
        mujoco.mjtGeom.mjGEOM_CAPSULE: "capsules",
        mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinders",
        mujoco.mjtGeom.mjGEOM_SPHERE: "spheres",
    }
    meshes = []
    for g in geoms:
        kind = by_type.get(int(model.geom_type[g]))
        if kind is not None:
            kinds[kind].append(g)
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            meshes.append(g)
    shapes: dict[str, rr.AsComponents] = {}
    if meshes:  # the mesh geoms of a body as one triangle mesh (Talos' URDF meshes)
        shapes["meshes"] = _body_mesh(model, meshes)
    for kind, ids in kinds.items():
        if not ids:
            continue
        pos, size = model.geom_pos[ids], model.geom_size[ids]
        quat = quat_wxyz_to_xyzw(model.geom_quat[ids])
        colors = np.array([_rgba(model, g) for g in ids])
        if kind == "boxes":
            shapes[kind] = rr.Boxes3D(
                half_sizes=size, centers=pos, quaternions=quat, colors=colors, fill_mode="solid"
            )
        elif kind == "spheres":
            shapes[kind] = rr.Ellipsoids3D(
                half_sizes=np.repeat(size[:, :1], 3, axis=1), centers=pos, colors=colors, fill_mode="solid"
            )
        elif kind == "cylinders":
            shapes[kind] = rr.Cylinders3D(
                lengths=2.0 * size[:, 1],
                radii=size[:, 0],
                centers=pos,
                quaternions=quat,
                colors=colors,
                fill_mode="solid",
            )
        else:  # Rerun capsules start at the translation and run along +z; MuJoCo's are centred.
            axis = np.array([_z_axis(model.geom_quat[g]) for g in ids])
            start = pos - axis * size[:, 1:2]
            shapes[kind] = rr.Capsules3D(
                lengths=2.0 * size[:, 1],
                radii=size[:, 0],
                translations=start,
                quaternions=quat,
                colors=colors,
            )
    return shapes


def _body_mesh(model: mujoco.MjModel, geoms: list[int]) -> rr.Mesh3D:
    """The mesh geoms ``geoms`` of one body as one ``Mesh3D`` in the body frame, each vertex in its geom's
    colour."""
    vertices, triangles, colors, offset = [], [], [], 0
    for g in geoms:
        mesh = int(model.geom_dataid[g])
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, model.geom_quat[g])
        vertices.append(model.mesh_vert[v0 : v0 + nv] @ rotation.reshape(3, 3).T + model.geom_pos[g])
        triangles.append(model.mesh_face[f0 : f0 + nf] + offset)
        colors.append(np.repeat(_rgba(model, g)[None, :], nv, axis=0))
        offset += nv
    return rr.Mesh3D(
        vertex_positions=np.vstack(vertices),
        triangle_indices=np.vstack(triangles),
        vertex_colors=np.vstack(colors),
    )


FLOOR_HALF_SIZE = 5.0
"""The drawn floor reaches at least this far from the origin along x and y [m]..."""
FLOOR_BEYOND_TERRAIN = 2.0
"""... and this far beyond every terrain box [m] (a storey's staircase ends 6-7 m out)."""


def floor_extent(terrain: Terrain) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) x, y corners [m] of the floor drawn under ``terrain``: the origin's square, grown to
    reach :data:`FLOOR_BEYOND_TERRAIN` past every box."""
    lo, hi = np.full(2, -FLOOR_HALF_SIZE), np.full(2, FLOOR_HALF_SIZE)
    for box in terrain.boxes:
        half = np.divide(box.size_xy, 2.0) + FLOOR_BEYOND_TERRAIN
        lo, hi = np.minimum(lo, np.subtract(box.center_xy, half)), np.maximum(hi, np.add(box.center_xy, half))
    return lo, hi


def world_statics(model: mujoco.MjModel, bodies: list[int], terrain: Terrain) -> dict[str, rr.AsComponents]:
    """The static 3-D content by entity path: axes convention, floor, terrain boxes, the bodies' shapes."""
    lo, hi = floor_extent(terrain)
    out: dict[str, rr.AsComponents] = {
        "world": rr.ViewCoordinates.RIGHT_HAND_Z_UP,
        "world/floor": rr.Boxes3D(
            centers=[*(0.5 * (lo + hi)), -0.005],
            half_sizes=[*(0.5 * (hi - lo)), 0.005],
            colors=(90, 100, 115),
            fill_mode="solid",
        ),
    }
    for box in terrain.boxes:
        out[f"world/terrain/{box.name}"] = rr.Boxes3D(
            centers=[*box.center_xy, box.height / 2.0],
            half_sizes=[*np.divide(box.size_xy, 2.0), box.height / 2.0],
            colors=(140, 128, 115),
            fill_mode="solid",
            labels=box.name,
        )
    for body in bodies:
        for kind, shape in body_shapes(model, body).items():
            out[f"world/robot/{body_name(model, body)}/{kind}"] = shape
    return out


def footstep_boxes(
    robot: RobotDescription,
    footholds: dict[tuple[int, str], tuple[np.ndarray, float]],
    horizon: set[tuple[int, str]],
) -> rr.Boxes3D:
    """Thin sole boxes (heel edge to toe tip) at footholds {(step index, side): (sole point, yaw)}.

    Index -1 is the initial stance ("start"); the steps in ``horizon`` (the preview) are drawn fainter.
    """
    back, front = -robot.heel_length, robot.toe_axis_x + robot.toe_length
    half = [(front - back) / 2.0, robot.foot_width / 2.0, 0.004]
    keys = sorted(footholds)
    centers, quats, colors, labels = [], [], [], []
    for key in keys:
        position, yaw = footholds[key]
        centers.append(position + rot_z(yaw) @ [(front + back) / 2.0, 0.0, half[2]])
        quats.append([0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0)])  # about z, (x, y, z, w)
        colors.append((*SIDE_COLORS[key[1]], 90 if key in horizon else 220))
        labels.append("start" if key[0] < 0 else f"step {key[0]}")
    return rr.Boxes3D(
        centers=centers,
        half_sizes=[half] * len(keys),
        quaternions=quats,
        colors=colors,
        labels=labels,
        fill_mode="solid",
    )


def _z_axis(quat_wxyz: np.ndarray) -> np.ndarray:
    """The local z axis of a rotation given as a MuJoCo quaternion (w, x, y, z)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat_wxyz, dtype=float))
    return mat.reshape(3, 3)[:, 2]


def _joint_groups(
    joint_names: tuple[str, ...], leg_joints: Mapping[str, Mapping[str, str]] | None = None
) -> dict[str, list[str]]:
    if leg_joints is None:  # Lola's names
        leg_joints = {side: {j: f"{side}_{j}" for j in LEG_JOINTS} for side in SIDES}
    groups = {f"{side} leg": list(leg_joints[side].values()) for side in SIDES}
    legs = {j for names in groups.values() for j in names}
    groups["pelvis, arms, head"] = [j for j in joint_names if j not in legs]
    return {k: [j for j in v if j in joint_names] for k, v in groups.items()}


def blueprint(
    joint_names: tuple[str, ...], leg_joints: Mapping[str, Mapping[str, str]] | None = None
) -> rrb.Blueprint:
    """3-D view and result on the left; joint angles (a tab per limb) over torso height, CoM/ZMP, forces.

    ``leg_joints``: per side, the leg's joints by role (``RobotDescription.leg_joints``; default Lola's)."""
    joint_tabs = rrb.Tabs(
        *[
            rrb.Grid(*[rrb.TimeSeriesView(origin=f"/joints/{j}", name=j) for j in names], name=group)
            for group, names in _joint_groups(joint_names, leg_joints).items()
        ],
        name="joint angles against limits",
    )
    bottom = rrb.Horizontal(
        rrb.TimeSeriesView(origin="/torso_height", name="torso height z_b vs z_min / z_max"),
        rrb.TimeSeriesView(origin="/", contents=["/com/x/**", "/zmp/x/**"], name="x: CoM and ZMP"),
        rrb.TimeSeriesView(origin="/", contents=["/com/y/**", "/zmp/y/**"], name="y: CoM and ZMP"),
        rrb.TimeSeriesView(origin="/forces", contents=["/forces/*/fz"], name="normal forces"),
    )
    left = rrb.Vertical(
        rrb.Spatial3DView(origin="/world", name="robot"),
        rrb.TextDocumentView(origin="/result", name="result"),
        row_shares=[4, 1],
    )
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Vertical(joint_tabs, bottom, row_shares=[3, 2]), column_shares=[2, 3]),
        collapse_panels=True,
    )
