"""Load ``models/rabbit.urdf`` into Drake ``MultibodyPlant`` objects and read its numbers back.

The URDF (Table I of Saglam & Byl 2013) is the one source of the model's numbers. Two plants
are built from it:

* the **pinned** swing-phase plant (5 DOF): the stance foot of leg ``a`` is a revolute pin
  at the world origin and the tree is re-rooted there (world → tip_a → femur_a → torso →
  femur_b → tip_b). The legs are identical, so after the relabeling of eq. 3 the same plant
  serves every step; only the visualisation needs to know which physical leg is in stance.
* the **floating** (extended) plant (7 DOF): a planar joint world → torso (hip position x, z
  and torso angle) plus the four actuated joints. The rigid impact of Section II-C and the
  meshcat visualisation use it.

`parameters_from_plant` reads the masses (kg), rotational inertias about the COM about y (kg m²),
link lengths (m) and COM offsets from the proximal joint (m) back from a plant as
`model.parameters.ModelParameters`, for code that must not depend on pydrake at run time (the
compiled step map). Every plant takes an optional `model` (`model.spec.ModelSpec`): its URDF
(`model.urdf_text`) and gravity replace the literal reading's.
"""
from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint, RevoluteJoint, WeldJoint

from .parameters import ModelParameters
from .spec import load_model

AXIS = np.array([0.0, -1.0, 0.0])  # every joint turns about -y: counterclockwise in the x-z view
LEGS = ("a", "b")


def _parse(plant: MultibodyPlant, model=None):
    """Add the walker of `model` (a `model.spec.ModelSpec`; None: the literal model) to
    `plant`, from its URDF text, with the model's gravity."""
    model = load_model(model)  # None: the literal model (models/rabbit.urdf is its rendering)
    instance = Parser(plant).AddModelsFromString(model.urdf(), "urdf")[0]
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -model.parameters().g])
    return instance


def make_floating_plant(scene_graph=None, model=None) -> MultibodyPlant:
    """The 7-DOF extended model: planar joint world→torso (x, z of the hip, torso angle ψ);
    `model`: a `model.spec.ModelSpec` (default: the literal reading's URDF)."""
    plant = MultibodyPlant(time_step=0.0)
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_planar_walker(plant, model)
    plant.Finalize()
    return plant


def add_planar_walker(plant: MultibodyPlant, model=None):
    """Add the walker of `model` to the unfinalized `plant` on the planar joint ``torso_planar``
    (world x-z plane → torso: hip x, z in m and the torso angle in rad, about -y); returns the
    model instance. `make_floating_plant` and the compliant-contact engine (`sim.contact`) use it."""
    instance = _parse(plant, model)
    # A frame whose x-y plane is the world x-z plane and whose z axis is world -y.
    R = RotationMatrix.MakeXRotation(np.pi / 2)
    F = plant.AddFrame(_offset("xz_plane_world", plant.world_frame(), R))
    M = plant.AddFrame(_offset("xz_plane_torso", plant.GetFrameByName("torso"), R))
    plant.AddJoint(PlanarJoint("torso_planar", F, M, damping=np.zeros(3)))
    return instance


def make_pinned_plant(model=None) -> MultibodyPlant:
    """The 5-DOF swing-phase model with the foot of leg ``a`` pinned at the world origin.

    Joint angles θ (rad), all about -y: ``stance_ankle`` (world → foot_a: the absolute angle
    of tip_a's frame), ``stance_knee_rev`` (tip_a → femur_a, = -knee_a), ``stance_hip_rev``
    (femur_a → torso, = -hip_a), then the URDF's ``hip_b`` and ``knee_b``.
    """
    plant = MultibodyPlant(time_step=0.0)
    _parse(plant, model)
    for name in ("hip_a", "knee_a", "foot_a"):
        X_PC = _joint_offset(plant, name)
        plant.RemoveJoint(plant.GetJointByName(name))
        _reverse(plant, name, X_PC)
    foot = plant.GetFrameByName("foot_a")
    plant.AddJoint(RevoluteJoint("stance_ankle", plant.world_frame(), foot, AXIS, damping=0.0))
    plant.Finalize()
    return plant


def _offset(name, parent_frame, R):
    from pydrake.multibody.tree import FixedOffsetFrame
    return FixedOffsetFrame(name, parent_frame, RigidTransform(R, np.zeros(3)))


def _joint_offset(plant, name) -> RigidTransform:
    """Pose of the joint's child frame in its parent link's frame (URDF origin)."""
    joint = plant.GetJointByName(name)
    return joint.frame_on_parent().GetFixedPoseInBodyFrame()


def _reverse(plant, name, X_PC: RigidTransform):
    """Re-add URDF joint ``name`` with parent and child swapped (same geometry)."""
    from pydrake.multibody.tree import FixedOffsetFrame
    urdf_parent, urdf_child = {"hip_a": ("torso", "femur_a"), "knee_a": ("femur_a", "tip_a"),
                               "foot_a": ("tip_a", "foot_a")}[name]
    child_body = plant.GetBodyByName(urdf_parent)
    at_joint = plant.AddFrame(FixedOffsetFrame(f"{name}_rev_frame", child_body.body_frame(), X_PC))
    parent_frame = plant.GetBodyByName(urdf_child).body_frame()
    if name == "foot_a":
        plant.AddJoint(WeldJoint(f"{name}_rev", parent_frame, at_joint, RigidTransform()))
    else:
        label = {"hip_a": "stance_hip_rev", "knee_a": "stance_knee_rev"}[name]
        plant.AddJoint(RevoluteJoint(label, parent_frame, at_joint, AXIS, damping=0.0))


def parameters_from_plant(plant: MultibodyPlant | None = None) -> ModelParameters:
    """Table I read back from a finalized plant built from a URDF (default: the literal
    model's floating plant): masses, inertias about the COM about y, lengths, COM offsets."""
    if plant is None:
        plant = make_floating_plant()

    def inertia(link):
        M = plant.GetBodyByName(link).default_spatial_inertia()
        com = M.get_com()
        I_com = M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
        return M.get_mass(), I_com[1, 1], com[2]

    context = plant.CreateDefaultContext()  # every joint angle zero: links along their z axes

    def length(parent, child):
        X = plant.CalcRelativeTransform(context, plant.GetFrameByName(parent), plant.GetFrameByName(child))
        return float(np.linalg.norm(X.translation()))

    mT, IT, cT = inertia("torso")
    mf, If, cf = inertia("femur_a")
    mt, It, ct = inertia("tip_a")
    for leg in LEGS[1:]:
        if (inertia(f"femur_{leg}"), inertia(f"tip_{leg}")) != ((mf, If, cf), (mt, It, ct)):
            raise ValueError(f"leg {leg} differs from leg a; the model needs identical legs")
    g = float(np.linalg.norm(plant.gravity_field().gravity_vector()))
    return ModelParameters(mT, mf, mt, IT, If, It, length("torso", "torso_top"), length("femur_a", "tip_a"),
                           length("tip_a", "foot_a"), cT, -cf, -ct, g)
