"""Volumetric sphere-plane foot contact after Gonthier et al. (2004), as in [Millard2011] Sec. 3.

Each foot carries two spheres (heel pad on the rear foot, metatarsal pad on the fore foot). For a
sphere of radius ``R`` whose lowest point is ``d`` below the ground (``0 < d <= 2R``):

.. math::

    V = \\pi d^2 (3R - d) / 3                     \\quad\\text{(penetrated cap volume [m³])}

    F_n = \\max(0,\\; k_v V (1 + a_v \\dot d))      \\quad\\text{(never pulls)}

    F_t = -\\mu F_n \\, v_t / \\sqrt{v_t^2 + v_s^2}   \\quad\\text{(regularised Coulomb)}

    F_t = -F_n \\,\\mathrm{clip}(k_b z + c_b v_t, -\\mu, \\mu),\\quad
    z_k = \\mathrm{clip}(z_{k-1} + h\\, v_t, -\\mu/k_b, \\mu/k_b)
    \\quad\\text{(bristle, \\texttt{"bristle"}, the default)}

with ``ḋ`` the penetration rate [m/s] and ``v_t`` the slip velocity of the body point at the
contact [m/s]. The force acts at the cap centroid projected on the ground plane, i.e. directly
below the sphere centre (the cap is symmetric about the vertical), so the friction force has a
lever ``R - d`` about the sphere centre. The ground normal is taken vertical also on uneven
terrain (``ground_height(x)``): a step edge is seen as a change of height, not of slope.

**Bristle friction** (``friction_model="bristle"``). A stance foot must not creep under a
tangential load below ``μ F_n``, which a regularised Coulomb law cannot give (it needs a slip
velocity ``≈ v_s F_t / (μ F_n)`` to make any force). The bristle law is the single-state
elasto-plastic friction model of Dupont, Hayward, Armstrong & Altpeter (2002, IEEE Trans.
Autom. Control 47:787) in its simplest form (purely elastic up to the sliding limit), written
per unit normal load as the LuGre-type bristle models used with volumetric contact by Gonthier
et al. (2004): each sphere carries a tangential bristle deflection ``z`` [m] (simulator state),
the friction is a spring-damper on it, ``F_t = −F_n (k_b z + c_b v_t)``, saturated at the
Coulomb limit ``|F_t| <= μ F_n``; the deflection follows the slip (``ż = v_t``) and is
clamped at ``|z| <= μ / k_b`` (the anchor is dragged along while sliding); it relaxes to 0 when
the sphere leaves the ground. Stiffness and damping scale with ``F_n``, so the deflection at
the sliding limit, ``μ / k_b``, does not depend on the load. The update is backward in ``z``
(``z_k`` uses the slip velocity of the state the force acts at), so the spring part never
creates energy (:func:`bristle_friction` and ``tests/test_contact.py``).

Parameters (defaults, :class:`ContactParameters`):

* ``k_v = 2e8 N/m³``: quiet standing (≈ 300 N on each heel) compresses the 35 mm heel pad by
  ≈ 4 mm and the metatarsal pad by ≈ 2-3 mm (the brief asks for "a few mm"); the in-vivo heel
  pad is softer than this at low load and stiffens as it compresses (Aerts et al. 1995).
* ``a_v = 0.58 s/m``: a heel drop at 0.5 m/s returns 70 % of its energy, the heel-pad figure of
  Bennett & Ker (1990). With this Hunt-Crossley-type law the returned fraction depends only on
  ``a_v`` × impact speed (not on mass or ``k_v``): 0.8 at 0.3 m/s, 0.6 at 0.9 m/s.
* ``μ = 0.8`` (shoe/foot on a dry floor), ``v_s = 0.1 m/s`` (the upper end of the 0.01-0.1 m/s
  of the planar gait model of Ackermann & van den Bogert 2010); ``v_s`` bounds the stable time
  step (smaller ``v_s`` = stiffer friction damping ``μ F_n / v_s``) and sets the creep of a
  loaded foot (slip ≈ ``v_s · F_t / (μ F_n)`` for small ratios), see docs/multibody.md.
* bristle ``k_b = 1000 1/m`` (a loaded foot stiffens tangentially by ``k_b F_n``, ≈ 0.8 MN/m
  for the whole standing body; the deflection at the sliding limit is ``μ / k_b`` = 0.8 mm),
  ``c_b = 3 s/m`` (about critical damping, ``2 sqrt(k_b F_n m)``, of a rear foot of effective
  tangential mass ≈ 0.4 kg at the heel; ζ ≈ 0.14 for the whole body swaying on its feet).
  These are model choices (shoe-sole shear compliance of the order of 1 mm), not measurements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validate import require_choice, require_positive, require_range

_NAN2 = (math.nan, math.nan)
#: Sphere names -> per sphere 0 (``*heel``), 1 (``*metatarsal``) or 2 (other), cached.
_PAD_KINDS: dict[tuple[str, ...], tuple[int, ...]] = {}


def pad_kind(name: str) -> int:
    """0 for a ``*heel`` sphere name, 1 for ``*metatarsal``, 2 for any other."""
    return 0 if name.endswith("heel") else 1 if name.endswith("metatarsal") else 2


def pads_loaded_from(spheres, threshold: float = 0.0) -> tuple[bool, bool]:
    """``(heel loaded, metatarsal loaded)`` of a foot from its spheres' normal forces.

    Args:
        spheres: ``(kind, normal force [N])`` per sphere, kind 0 for a ``*heel`` sphere, 1 for
            a ``*metatarsal`` one, 2 for any other (:func:`pad_kind` of its name).
        threshold: With both pads loaded, the lighter pad counts as unloaded when its total
            normal force is below this [N] (0: any force > 0 loads a pad).
    """
    loaded = [False, False, False]  # heel, metatarsal, other
    total = [0.0, 0.0, 0.0]
    for kind, f in spheres:
        if f > 0.0:
            loaded[kind] = True
        total[kind] += f
    heel, meta = loaded[0], loaded[1]
    if heel and meta and threshold > 0.0 and min(total[0], total[1]) < threshold:
        return total[0] >= total[1], total[1] > total[0]
    return heel, meta


#: Friction laws of :class:`ContactParameters`.
FRICTION_MODELS = ("bristle", "coulomb")


@dataclass(frozen=True)
class ContactParameters:
    """Volumetric contact parameters (validated on construction).

    Attributes:
        stiffness: Volumetric stiffness ``k_v`` [N/m³], > 0.
        damping: Volumetric damping ``a_v`` [s/m], >= 0.
        friction: Coulomb friction coefficient ``μ`` [-], in [0, 3].
        slip_velocity: Friction regularisation speed ``v_s`` [m/s], > 0 (``"coulomb"``).
        friction_model: ``"bristle"`` (stiction, the default) or ``"coulomb"`` (regularised).
        bristle_stiffness: ``k_b`` [1/m]: tangential stiffness per newton of normal force
            (``k_b F_n`` [N/m]), in [1, 1e6].
        bristle_damping: ``c_b`` [s/m]: tangential damping per newton of normal force
            (``c_b F_n`` [N·s/m]), in [0, 1e3].
    """

    stiffness: float = 2.0e8
    damping: float = 0.58
    friction: float = 0.8
    slip_velocity: float = 0.1
    friction_model: str = "bristle"
    bristle_stiffness: float = 1000.0
    bristle_damping: float = 3.0

    def __post_init__(self) -> None:
        require_positive("stiffness", self.stiffness, "N/m³")
        require_positive("damping", self.damping, "s/m", allow_zero=True)
        require_range("friction", self.friction, 0.0, 3.0)
        require_positive("slip_velocity", self.slip_velocity, "m/s")
        require_choice("friction_model", self.friction_model, FRICTION_MODELS)
        require_range("bristle_stiffness", self.bristle_stiffness, 1.0, 1e6, "1/m")
        require_range("bristle_damping", self.bristle_damping, 0.0, 1e3, "s/m")


def cap_volume(depth: float, radius: float) -> float:
    """Volume of the cap of a sphere of ``radius`` [m] cut ``depth`` [m] deep [m³].

    ``π d² (3R − d) / 3`` for ``0 <= d <= 2R``; 0 for ``d <= 0``; the whole sphere beyond 2R.
    """
    d = min(max(depth, 0.0), 2.0 * radius)
    return math.pi * d * d * (3.0 * radius - d) / 3.0


def cap_centroid_depth(depth: float, radius: float) -> float:
    """Depth of the cap-volume centroid below the ground plane [m] (0 if not in contact).

    The centroid of a cap of height ``h`` is ``3 (2R − h)² / (4 (3R − h))`` from the sphere
    centre; the plane is ``R − h`` from the centre.
    """
    h = min(max(depth, 0.0), 2.0 * radius)
    if h <= 0.0:
        return 0.0
    return 3.0 * (2.0 * radius - h) ** 2 / (4.0 * (3.0 * radius - h)) - (radius - h)


def normal_force(
    depth: float, depth_rate: float, radius: float, params: ContactParameters
) -> float:
    """Gonthier volumetric normal force ``max(0, k_v V (1 + a_v ḋ))`` [N].

    Args:
        depth: Penetration of the sphere's lowest point below the ground [m].
        depth_rate: ``ḋ`` [m/s], positive while compressing.
        radius: Sphere radius [m].
        params: Contact parameters.
    """
    if depth <= 0.0:
        return 0.0
    f = params.stiffness * cap_volume(depth, radius) * (1.0 + params.damping * depth_rate)
    return f if f > 0.0 else 0.0


def friction_force(normal: float, slip: float, params: ContactParameters) -> float:
    """Regularised Coulomb friction ``−μ F_n v_t / sqrt(v_t² + v_s²)`` [N]."""
    vs = params.slip_velocity
    return -params.friction * normal * slip / math.sqrt(slip * slip + vs * vs)


def bristle_friction(
    normal: float, slip: float, deflection: float, dt: float, params: ContactParameters
) -> tuple[float, float]:
    """Bristle (elasto-plastic) friction force and the updated bristle deflection.

    ``z = clip(z_prev + dt · v_t, ±μ/k_b)``, ``F_t = −F_n clip(k_b z + c_b v_t, ±μ)``
    (module doc; Dupont et al. 2002). The simulator inlines the same arithmetic.

    Args:
        normal: Normal force ``F_n`` [N] (>= 0); 0 gives no force and a relaxed bristle.
        slip: Tangential slip velocity ``v_t`` of the body point at the contact [m/s].
        deflection: Bristle deflection ``z`` at the previous step [m].
        dt: Time since that step [s] (>= 0).
        params: Contact parameters (``friction``, ``bristle_stiffness``, ``bristle_damping``).

    Returns:
        ``(F_t [N], z [m])``: the friction force on the foot and the deflection it acts with.
    """
    if normal <= 0.0:
        return 0.0, 0.0
    mu, kb = params.friction, params.bristle_stiffness
    z_max = mu / kb
    z = deflection + dt * slip
    z = z_max if z > z_max else (-z_max if z < -z_max else z)
    r = kb * z + params.bristle_damping * slip
    r = mu if r > mu else (-mu if r < -mu else r)
    return -normal * r, z


class SphereContact(NamedTuple):
    """The state of one contact sphere.

    Attributes:
        name: Frame name (``"left_heel"``...).
        depth: Penetration [m] (negative = gap).
        volume: Penetrated cap volume [m³].
        normal_force: [N] (>= 0).
        force: World ``(F_x, F_z)`` on the foot [N].
        point: Point of application ``(x, z)`` on the ground [m] (NaN if unloaded).
        slip_velocity: Tangential slip speed of the contact point [m/s].
        bristle_deflection: Bristle deflection ``z`` the friction acts with [m] (0 for
            ``"coulomb"`` and off the ground).
    """

    name: str
    depth: float
    volume: float
    normal_force: float
    force: np.ndarray
    point: np.ndarray
    slip_velocity: float
    bristle_deflection: float = 0.0


class SphereBuffer:
    """A copy of the simulator's per-sphere rows (an (8, n) array: depth [m], volume [m³],
    f_x [N], f_z [N], p_x [m], p_z [m], slip [m/s], bristle [m]) with the sphere names,
    converted to tuples on the first read (shared by both feet)."""

    __slots__ = ("names", "_arr", "_rows", "_fz")

    def __init__(self, names: tuple[str, ...], arr: np.ndarray) -> None:
        self.names = names
        self._arr = arr
        self._rows: tuple | None = None
        self._fz: list | None = None

    def fz(self) -> list:
        """The normal forces [N], one per sphere (only this row converted)."""
        if self._fz is None:
            self._fz = self._arr[3].tolist()
        return self._fz

    def rows(self) -> tuple:
        """``(names, depth, volume, fx, fz, px, pz, slip, bristle)``, tuples per sphere."""
        if self._rows is None:
            self._rows = (self.names, *map(tuple, self._arr.tolist()))
        return self._rows


class FootContact:
    """Net ground reaction on one foot.

    Attributes:
        side: ``"left"`` or ``"right"``.
        normal_force: Sum of the spheres' normal forces [N].
        force: World ``(F_x, F_z)`` [N].
        cop: Centre of pressure ``(x, z)`` [m] world (NaN when unloaded).
        in_contact: True when the normal force is > 0.
        spheres: Per-sphere detail (heel, metatarsal).

    The simulator builds these lazily from a snapshot of its per-sphere buffers: the sums
    are formed on the first read of any attribute, the sphere detail on the first read of
    ``spheres`` (a stepping loop that does not look at the contacts pays ≈ 1 µs for them).
    """

    __slots__ = ("side", "_n", "_force", "_cop", "_spheres", "_raw", "_snap", "_idx")

    def __init__(
        self,
        side: str,
        normal_force: float | None = None,
        force: np.ndarray | None = None,
        cop: np.ndarray | None = None,
        in_contact: bool | None = None,
        spheres: tuple[SphereContact, ...] | None = None,
        raw: tuple | None = None,
    ) -> None:
        self.side = side
        self._n = normal_force
        self._force = force
        self._cop = cop
        self._spheres = spheres
        self._raw = raw
        self._snap = None
        self._idx: tuple[int, ...] = ()

    @classmethod
    def _from_snapshot(
        cls, side: str, snap: tuple | SphereBuffer, idx: tuple[int, ...]
    ) -> FootContact:
        """Lazy foot: ``snap = (names, depth, volume, fx, fz, px, pz, slip, bristle)`` tuples
        (or a :class:`SphereBuffer` of them), ``idx`` the sphere indices of this side."""
        foot = cls.__new__(cls)
        foot.side = side
        foot._n = foot._force = foot._cop = foot._spheres = foot._raw = None
        foot._snap = snap
        foot._idx = idx
        return foot

    @classmethod
    def _from_summary(
        cls,
        side: str,
        snap: SphereBuffer,
        idx: tuple[int, ...],
        summary: np.ndarray,
        normal_force: float,
    ) -> FootContact:
        """Foot whose sums are already formed (the simulator's block kernel, the terms and
        order of :meth:`_summarise`): ``summary = (F_x [N], F_n [N], cop_x [m], cop_z [m])``
        (a read-only view: ``force`` and ``cop`` are its halves), ``normal_force`` [N]."""
        foot = cls.__new__(cls)
        foot.side = side
        foot._spheres = foot._raw = None
        foot._n = normal_force
        foot._force = summary[:2]
        foot._cop = summary[2:]
        foot._snap = snap
        foot._idx = idx
        return foot

    def _rows(self) -> tuple:
        snap = self._snap
        return snap.rows() if type(snap) is SphereBuffer else snap  # type: ignore[return-value]

    def _summarise(self) -> None:
        names, depth, vol, fx, fz, px, pz, slip, zb = self._rows()
        n_tot = fx_t = mx = mz = 0.0
        for i in self._idx:
            fn = fz[i]
            if fn > 0.0:
                n_tot += fn
                mx += fn * px[i]
                mz += fn * pz[i]
            fx_t += fx[i]
        self._n = n_tot
        self._force = np.array((fx_t, n_tot))
        self._cop = np.array((mx / n_tot, mz / n_tot)) if n_tot > 0.0 else np.array(_NAN2)

    @property
    def normal_force(self) -> float:
        if self._n is None:
            snap = self._snap
            if type(snap) is SphereBuffer:
                # the sum of _summarise(), same terms in the same order, without converting
                # the other rows (a gait schedule reads only this, every step)
                fz = snap.fz()
                n_tot = 0.0
                for i in self._idx:
                    fn = fz[i]
                    if fn > 0.0:
                        n_tot += fn
                self._n = n_tot
            else:
                self._summarise()
        return self._n  # type: ignore[return-value]

    @property
    def force(self) -> np.ndarray:
        if self._force is None:
            self._summarise()
        return self._force  # type: ignore[return-value]

    @property
    def cop(self) -> np.ndarray:
        if self._cop is None:
            self._summarise()
        return self._cop  # type: ignore[return-value]

    @property
    def in_contact(self) -> bool:
        return self.normal_force > 0.0

    def sphere_normal_forces(self) -> dict[str, float]:
        """Normal force of each of this foot's spheres by name [N] (the ``normal_force``
        of :attr:`spheres`, without building the per-sphere detail)."""
        snap = self._snap
        if type(snap) is SphereBuffer:
            fz, names = snap.fz(), snap.names
            return {names[i]: fz[i] for i in self._idx}
        return {sp.name: sp.normal_force for sp in self.spheres}

    def pads_loaded(self, threshold: float = 0.0) -> tuple[bool, bool]:
        """``(heel loaded, metatarsal loaded)``: whether any of this foot's spheres named
        ``*heel`` / ``*metatarsal`` carries a normal force > 0 (from the per-sphere buffers,
        without building :attr:`spheres`). With both pads loaded and ``threshold`` > 0 [N],
        the pad whose total normal force is below it (the lighter one) counts as unloaded."""
        snap = self._snap
        if type(snap) is SphereBuffer:
            fz, names = snap.fz(), snap.names
            kinds = _PAD_KINDS.get(names)
            if kinds is None:
                kinds = _PAD_KINDS[names] = tuple(pad_kind(n) for n in names)
            pairs = [(kinds[i], fz[i]) for i in self._idx]
        else:
            pairs = [(pad_kind(sp.name), sp.normal_force) for sp in self.spheres]
        return pads_loaded_from(pairs, threshold)

    @property
    def spheres(self) -> tuple[SphereContact, ...]:
        if self._spheres is None:
            if self._snap is not None:
                names, depth, vol, fx, fz, px, pz, slip, zb = self._rows()
                raw = tuple(
                    (names[i], depth[i], vol[i], fx[i], fz[i], px[i], pz[i], slip[i], zb[i])
                    for i in self._idx
                )
            else:
                raw = self._raw or ()
            out = []
            for nm, depth, vol, fx, fn, px, pz, slip, z in raw:
                pt = np.array((px, pz)) if fn > 0.0 else np.array(_NAN2)
                out.append(SphereContact(nm, depth, vol, fn, np.array((fx, fn)), pt, slip, z))
            self._spheres = tuple(out)
        return self._spheres

    def __repr__(self) -> str:
        return (
            f"FootContact(side={self.side!r}, normal_force={self.normal_force:.6g}, "
            f"force={self.force}, cop={self.cop}, in_contact={self.in_contact})"
        )


class FootContacts(NamedTuple):
    """Both feet's contacts: ``contacts["left"]`` or ``contacts.left``."""

    left: FootContact
    right: FootContact

    def __getitem__(self, key):  # type: ignore[override]
        if key == "left":
            return self.left
        if key == "right":
            return self.right
        return tuple.__getitem__(self, key)

    @property
    def total_normal_force(self) -> float:
        """Sum of both feet's normal forces [N]."""
        return self.left.normal_force + self.right.normal_force


def foot_contacts_from_arrays(
    names: tuple[str, ...],
    sides: tuple[str, ...],
    depth: list[float],
    volume: list[float],
    fx: list[float],
    fz: list[float],
    px: list[float],
    pz: list[float],
    slip: list[float],
    bristle: list[float] | None = None,
) -> FootContacts:
    """Assemble :class:`FootContacts` from per-sphere sequences (normal = ``fz``, vertical).

    ``px``, ``pz`` are the points of application on the ground [m]; forces [N]; ``bristle``
    the bristle deflections [m] (None: zeros). Sums and per-sphere detail are formed on first
    read.
    """
    n = len(names)
    zb = tuple(bristle) if bristle is not None else (0.0,) * n
    snap = (
        tuple(names),
        tuple(depth),
        tuple(volume),
        tuple(fx),
        tuple(fz),
        tuple(px),
        tuple(pz),
        tuple(slip),
        zb,
    )
    left = tuple(i for i in range(n) if sides[i] == "left")
    right = tuple(i for i in range(n) if sides[i] == "right")
    return foot_contacts_from_snapshot(snap, left, right)


def foot_contacts_from_snapshot(
    snap: tuple | SphereBuffer, left: tuple[int, ...], right: tuple[int, ...]
) -> FootContacts:
    """Lazy :class:`FootContacts` over ``snap = (names, depth, volume, fx, fz, px, pz, slip,
    bristle)`` (tuples, per sphere; [m], [m³], [N], [m/s]) or a :class:`SphereBuffer`;
    ``left``/``right`` index the spheres."""
    return FootContacts(
        FootContact._from_snapshot("left", snap, left),
        FootContact._from_snapshot("right", snap, right),
    )
