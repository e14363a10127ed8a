"""MJCF generation (MjSpec) of the arm as hinge chains: the MuJoCo evaluation plant.

Each link of length l is cut into N segments, dl = l/N, in the midpoint ("rigid finite
element") layout: a rigid half-segment dl/2 fixed at the root, N bending hinges at
x_i = (i + ½) dl, each with stiffness k = EI/dl, N − 1 full segments between them and a
last half-segment dl/2 that carries the tip. The clamped beam's frequencies come out
+0.23 %, +0.80 %, +1.30 % high at N = 10, second order in 1/N (tests/plants/test_mujoco_plant.py).

Damping: stiffness-proportional, c = β k with β = 2ζ/ω1 (ω1 the link's clamped-free first
frequency): classical damping in hinge coordinates, so the first mode gets exactly ζ
and mode n gets ζ ω_n/ω1 (the analytic model puts ζ on every mode; README).

Integrator: implicitfast, timestep 1e-4 s. Joint stiffness stays explicit under every
MuJoCo integrator, so the step must satisfy ω_max·dt < 2 with ω_max ≈ 27 N² rad/s for
the seed link (0.74 ms at N = 10); 1e-4 s keeps ω_max·dt ≤ 1.1 up to N = 20 and resolves
the first modes (< 60 rad/s) with phase error < 1e-4 per step. Joint damping is
integrated implicitly. Gravity acts along −z, the hinge axes: it does no work.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from flexarm_mj.constants import DEFAULT_SEGMENTS, SIM_DT, TORQUE_LIMITS
from flexarm_mj.errors import ParameterError
from flexarm_mj.model.beam import clamped_free_root
from flexarm_mj.model.params import ArmParams, LinkParams, seed_params

__all__ = ["DEFAULT_SEGMENTS", "SIM_DT", "TORQUE_LIMITS", "build_spec", "build_model", "model_xml",
           "MODELS_DIR", "hinge_positions", "build_beam_spec", "rest_frequencies", "joint_space_matrices", "add_scene",
           "build_scene_model", "scene_xml", "write_models", "CAMERA_POS"]

#: Colours of the two links: dark and saturated, the most visible objects on the light floor
#: (the video's legend names them; a test measures their contrast).
LINK_RGBA = ([0.08, 0.16, 0.42, 1.0], [0.05, 0.38, 0.62, 1.0])
#: Visual radius of the beam capsules, m (no collision, no mass).
BEAM_RADIUS = 0.018
#: The generated MJCF files: the repository's top-level models/ in a source checkout (an
#: editable install), which an installed wheel ships as flexarm_mj/models/ (pyproject.toml's
#: package-dir); a test keeps them equal to what the generator writes.
_PACKAGED = Path(__file__).resolve().parents[1] / "models"
MODELS_DIR = _PACKAGED if (_PACKAGED / "scene.xml").is_file() else Path(__file__).resolve().parents[2] / "models"


def hinge_positions(link: LinkParams, segments: int) -> np.ndarray:
    """x_i = (i + ½) dl of the N bending hinges along a link, m."""
    dl = link.length / segments
    return (np.arange(segments) + 0.5) * dl


def _inertial(body, mass: float, com_x: float, izz: float) -> None:
    # Planar motion: only izz matters. ixx = iyy = izz satisfies MuJoCo's triangle inequality.
    body.mass = mass
    body.ipos = [com_x, 0.0, 0.0]  # must be set with mass/inertia, else the inertial is dropped
    body.inertia = [izz, izz, izz]
    body.explicitinertial = True


def _segment(body, length: float, rgba) -> None:
    if length <= 0:
        return
    g = body.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    g.fromto = [0.0, 0.0, 0.0, length, 0.0, 0.0]
    g.size = [BEAM_RADIUS, 0.0, 0.0]
    g.rgba = rgba
    g.contype = g.conaffinity = 0
    g.mass = 0.0
    g.density = 0.0


def _rod(rho: float, length: float):
    m = rho * length
    return m, length / 2, m * length**2 / 12


def _add_link(parent, name: str, link: LinkParams, segments: int, zeta: float, j_root: float,
              m_tip: float, j_tip: float, joint_name: str | None, rgba, root_pos):
    """Append one flexible link below ``parent`` (root hinge ``joint_name``, or clamped
    when None); returns its last body (the tip body) and that body's length."""
    dl = link.length / segments
    k = link.EI / dl
    w1 = clamped_free_root(1) ** 2 * math.sqrt(link.EI / (link.rho * link.length**4))
    damping = 2.0 * zeta / w1 * k
    # Root body: the clamp, hub inertia and the first half segment.
    body = parent.add_body(name=f"{name}_seg0", pos=list(root_pos))
    if joint_name is not None:
        body.add_joint(name=joint_name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    m, cx, izz = _rod(link.rho, dl / 2)
    _inertial(body, m, cx, izz + j_root)
    _segment(body, dl / 2, rgba)
    for i in range(1, segments + 1):
        pos = [dl / 2 if i == 1 else dl, 0.0, 0.0]
        body = body.add_body(name=f"{name}_seg{i}", pos=pos)
        j = body.add_joint(name=f"{name}_flex{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
        # mujoco 4: stiffness and damping are arrays (polynomial coefficients); [c, 0, 0] is linear.
        j.stiffness = [k, 0.0, 0.0]
        j.damping = [damping, 0.0, 0.0]
        last = i == segments
        seg_len = dl / 2 if last else dl
        m, cx, izz = _rod(link.rho, seg_len)
        if last and m_tip > 0:
            # Tip mass at the segment's end: combine with the half segment about their COM.
            mt = m + m_tip
            c = (m * cx + m_tip * seg_len) / mt
            izz = izz + m * (cx - c) ** 2 + m_tip * (seg_len - c) ** 2
            m, cx = mt, c
        _inertial(body, m, cx, izz + (j_tip if last else 0.0))
        _segment(body, seg_len, rgba)
    return body, dl / 2


def _empty_spec(name: str, sim_dt: float) -> mujoco.MjSpec:
    """Compiler and options shared by every generated model (see the module docstring)."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = sim_dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.disableflags = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return spec


def build_spec(params: ArmParams | None = None, segments: int = DEFAULT_SEGMENTS,
               sim_dt: float = SIM_DT) -> mujoco.MjSpec:
    """MjSpec of the arm for any ArmParams and any N (segments per link, 2..100)."""
    params = params or seed_params()
    if not (isinstance(segments, int) and 2 <= segments <= 100):
        raise ParameterError(f"segments must be an integer in 2..100, got {segments!r}")
    if not 0 < sim_dt <= 1e-2:
        raise ParameterError(f"sim_dt must be in (0, 0.01] s, got {sim_dt!r}")
    spec = _empty_spec("flexarm", sim_dt)
    p = params
    z = p.damping_ratio
    tip1, half1 = _add_link(spec.worldbody, "link1", p.link1, segments, z, p.hub1_inertia,
                            p.elbow_mass, p.elbow_inertia, "theta1", LINK_RGBA[0], (0, 0, 0))
    tip1.add_site(name="elbow", pos=[half1, 0, 0], size=[0.02, 0, 0], rgba=[0.2, 0.2, 0.2, 1])
    tip2, half2 = _add_link(tip1, "link2", p.link2, segments, z, p.hub2_inertia, p.payload_mass,
                            p.payload_inertia, "theta2", LINK_RGBA[1], (half1, 0, 0))
    tip2.add_site(name="tip", pos=[half2, 0, 0], size=[0.02, 0, 0], rgba=[0.9, 0.2, 0.1, 1])
    for jname, act, lim in (("theta1", "hub_motor", TORQUE_LIMITS[0]), ("theta2", "elbow_motor", TORQUE_LIMITS[1])):
        a = spec.add_actuator(name=act, target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_motor()
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = [-lim, lim]
    for jname in ("theta1", "theta2"):
        spec.add_sensor(name=f"{jname}_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=jname)
    for jname in ("theta1", "theta2"):
        spec.add_sensor(name=f"{jname}_vel", type=mujoco.mjtSensor.mjSENS_JOINTVEL,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=jname)
    spec.add_sensor(name="tip_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="tip")
    return spec


def build_beam_spec(link: LinkParams, segments: int = DEFAULT_SEGMENTS, zeta: float = 0.0,
                    sim_dt: float = SIM_DT) -> mujoco.MjSpec:
    """One clamped-free link alone (root welded to the world), for checking the layout."""
    spec = _empty_spec("clamped_beam", sim_dt)
    _add_link(spec.worldbody, "beam", link, segments, zeta, 0.0, 0.0, 0.0, None, [0.7, 0.7, 0.7, 1], (0, 0, 0))
    return spec


def build_model(params: ArmParams | None = None, segments: int = DEFAULT_SEGMENTS,
                sim_dt: float = SIM_DT) -> mujoco.MjModel:
    return build_spec(params, segments, sim_dt).compile()


def model_xml(params: ArmParams | None = None, segments: int = DEFAULT_SEGMENTS) -> str:
    """The MJCF text of :func:`build_spec` (the committed models/flexarm.xml for defaults)."""
    spec = build_spec(params, segments)
    spec.compile()
    return spec.to_xml()


def joint_space_matrices(model: mujoco.MjModel, data: mujoco.MjData):
    """(M, K, D) of a hinge-chain model at data's configuration (mj_forward is run): the
    joint-space mass matrix (mj_fullM), joint stiffness and joint damping, each (nv, nv)."""
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    K = np.diag(model.jnt_stiffness[model.dof_jntid])
    return M, K, np.diag(model.dof_damping)


def rest_frequencies(model: mujoco.MjModel, qpos=None) -> np.ndarray:
    """Undamped natural frequencies (rad/s) of a compiled hinge-chain model at rest at qpos;
    zero (rigid-body) modes dropped. Sorted ascending."""
    data = mujoco.MjData(model)
    if qpos is not None:
        data.qpos[:] = qpos
    M, K, _ = joint_space_matrices(model, data)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    return np.sqrt(w2[w2 > 1e-9 * max(1.0, w2.max())])


def rest_damped_modes(model: mujoco.MjModel, theta1: float = 0.0, theta2: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Coupled modes of a compiled hinge-chain model at rest with the joints at (θ1, θ2)
    rad and straight links, with its joint damping: (ω_n rad/s, ζ), ascending; rigid-body
    modes dropped (:func:`flexarm_mj.model.arm.damped_modes`)."""
    from flexarm_mj.model.arm import damped_modes

    data = mujoco.MjData(model)
    data.qpos[model.joint("theta1").qposadr[0]] = theta1
    data.qpos[model.joint("theta2").qposadr[0]] = theta2
    return damped_modes(*joint_space_matrices(model, data))


#: The fixed camera of the scene: straight down over the workspace (the arm moves in the
#: x-y plane, the reference line runs from (1, −1) to (1.9, 0)).
CAMERA_POS = (0.9, -0.25, 3.3)


def add_scene(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Add light, floor and the fixed camera ``overview`` (used by scene.xml and the renderer)."""
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=512, height=512,
                           rgb1=[0.93, 0.93, 0.93], rgb2=[0.86, 0.86, 0.88])
    mat = spec.add_material(name="floor")
    mat.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = tex.name
    mat.texrepeat = [8, 8]
    wb = spec.worldbody
    # No shadow: under a light straight above a top-down camera it falls behind the arm and
    # never shows, while its 4096² shadow map is most of a frame's cost on a software
    # rasteriser (llvmpipe, 640 × 480: 7.7 fps with it, 34 without).
    wb.add_light(name="sun", pos=[0.9, -0.3, 4.0], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7], castshadow=False)
    floor = wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05],
                        pos=[0.9, -0.3, -0.05], material="floor")
    floor.contype = floor.conaffinity = 0
    wb.add_geom(name="base", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.06, 0.02, 0],
                pos=[0, 0, -0.03], rgba=[0.3, 0.3, 0.35, 1], contype=0, conaffinity=0)
    wb.add_camera(name="overview", pos=list(CAMERA_POS), fovy=45.0)
    return spec


def build_scene_model(params: ArmParams | None = None, segments: int = DEFAULT_SEGMENTS) -> mujoco.MjModel:
    """The arm with light, floor and camera, compiled (for rendering any variant)."""
    return add_scene(build_spec(params, segments)).compile()


def scene_xml() -> str:
    """models/scene.xml: includes flexarm.xml and adds the scene parts of :func:`add_scene`."""
    import xml.etree.ElementTree as ET

    spec = add_scene(mujoco.MjSpec())
    spec.modelname = "flexarm_scene"
    spec.compile()
    root = ET.fromstring(spec.to_xml())
    keep = [el for el in root if el.tag in ("visual", "asset", "worldbody")]
    body = "\n".join(ET.tostring(el, encoding="unicode").rstrip() for el in keep)
    return ('<mujoco model="flexarm_scene">\n  <!-- Generated by flexarm_mj.plants.mjcf.scene_xml; '
            'open this file in the MuJoCo viewer. -->\n  <include file="flexarm.xml"/>\n'
            + "\n".join("  " + line for line in body.splitlines()) + "\n</mujoco>\n")


def write_models(directory: Path = MODELS_DIR) -> tuple[Path, Path]:
    """Write models/flexarm.xml and models/scene.xml from the generator (the defaults)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    a, b = directory / "flexarm.xml", directory / "scene.xml"
    a.write_text(model_xml())
    b.write_text(scene_xml())
    return a, b
