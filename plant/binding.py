"""The plant's C core (plant/core/plant.h) bound to Python: a model's ints/reals buffers, built and
checked from its arrays, and one ``PlantCore`` per model holding the C model, its data block and
the staging arrays of every call.

Each call copies its inputs into arrays allocated once (whose addresses are taken once), makes one
ctypes call that does the whole evaluation, and returns copies of the outputs: a call from Python
costs about a microsecond beyond the C itself. The functions are called with the GIL held
(``ccore.declare(..., gil=True)``): a model's data block is scratch shared by its calls.
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_double, c_int, c_void_p

import numpy as np

from . import ccore
from .errors import StateError, VehicleError

UVMS_OK, UVMS_SINGULAR, UVMS_BAD_INPUT, UVMS_NONFINITE = 0, 1, 2, 3

_REAL_FIELDS = (("E_tree", 9), ("r_tree", 3), ("axis", 3), ("I", 36), ("I_rb", 36), ("mass", 1), ("cg", 3),
                ("volume", 1), ("cb", 3), ("D_lin", 36), ("D_quad", 6), ("r_d", 3))
_THRUSTER_FIELDS = (("thr_pos", 3), ("thr_dir", 3))
_DATA_FIELDS = ("E", "gl", "v", "vJ", "f", "a", "fr", "c", "IA", "pA", "U", "Dd", "uu", "Ia", "work", "R", "o", "J",
                "Jd", "W", "W2", "zeta_r", "acc", "xr", "xs", "k")


class _Model(ctypes.Structure):
    _fields_ = [("nb", c_int), ("n", c_int), ("m", c_int), ("parent", POINTER(c_int)), ("thr_link", POINTER(c_int)),
                ("gravity", c_double), ("rho", c_double)] + \
               [(name, POINTER(c_double)) for name, _ in _REAL_FIELDS + _THRUSTER_FIELDS]


class _Data(ctypes.Structure):
    _fields_ = [(name, POINTER(c_double)) for name in _DATA_FIELDS]


# ----------------------------------------------------------------------------------------------
# The model's buffers (docs/core.md, "plant"), checked


def _is_spd(A: np.ndarray) -> bool:
    if not np.allclose(A, A.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(A).max()))):
        return False
    try:
        np.linalg.cholesky(0.5 * (A + A.T))
    except np.linalg.LinAlgError:
        return False
    return True


def check_arrays(arrays, source: str, link_names: list[str] | None = None) -> None:
    """Refuse model arrays that would make the core divide by zero or index out of range, naming the
    file (``source``) and the field: a non-positive base or total mass, a negative link mass, a rigid or
    generalised inertia that is not symmetric positive definite, a parent or thruster link index out of
    range, a joint axis or thrust direction that is not a unit vector, a value that is not finite."""
    a = arrays
    nb = int(np.shape(a.parent)[0])
    names = link_names or [str(i) for i in range(nb)]
    if nb < 1:
        raise VehicleError(source, "links", "a vehicle needs at least its base link")
    for name, _ in _REAL_FIELDS + _THRUSTER_FIELDS:
        value = np.asarray(getattr(a, name), float)
        if not np.isfinite(value).all():
            k = int(np.flatnonzero(~np.isfinite(value).reshape(value.shape[0], -1).all(axis=1))[0])
            what = f"links[{names[k]}]" if name not in ("thr_pos", "thr_dir") else f"thrusters[{k}]"
            raise VehicleError(source, f"{what}.{name}", "must be finite")
    if not np.isfinite(a.env).all():
        raise VehicleError(source, "gravity", "gravity and fluid density must be finite")
    parent = np.asarray(a.parent)
    if parent[0] != -1:
        raise VehicleError(source, f"links[{names[0]}].parent", "the base has no parent (index -1)")
    for i in range(1, nb):
        if not 0 <= parent[i] < i:
            raise VehicleError(source, f"joints[{i - 1}].parent",
                               f"index {parent[i]} out of range (links in tree order: 0 <= parent < {i})")
        if abs(np.linalg.norm(a.axis[i]) - 1.0) > 1e-9:
            raise VehicleError(source, f"joints[{i - 1}].axis", "must be a unit vector")
    if not a.mass[0] > 0:
        raise VehicleError(source, f"links[{names[0]}].mass", f"must be positive (got {a.mass[0]:g})")
    for i in range(nb):
        if a.mass[i] < 0:
            raise VehicleError(source, f"links[{names[i]}].mass", f"must be non-negative (got {a.mass[i]:g})")
        if a.mass[i] > 0 and not _is_spd(np.asarray(a.I_rb[i])):
            raise VehicleError(source, f"links[{names[i]}].inertia", "the rigid-body inertia is not positive definite")
        if not _is_spd(np.asarray(a.I[i])):
            raise VehicleError(source, f"links[{names[i]}].inertia",
                               "the generalised inertia (rigid + added mass) is not positive definite")
    for k, link in enumerate(np.asarray(a.thr_link)):
        if not 0 <= link < nb:
            raise VehicleError(source, f"thrusters[{k}].link", f"index {link} out of range (0 <= link < {nb})")
        if abs(np.linalg.norm(a.thr_dir[k]) - 1.0) > 1e-9:
            raise VehicleError(source, f"thrusters[{k}].direction", "must be a unit vector")


def core_buffers(arrays, source: str = "<model>", link_names: list[str] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The (ints, reals) buffers of the model arrays (``check_arrays`` first)."""
    check_arrays(arrays, source, link_names)
    a = arrays
    nb, m = int(np.shape(a.parent)[0]), int(np.shape(a.thr_link)[0])
    ints = np.concatenate([[nb, m], np.asarray(a.parent), np.asarray(a.thr_link)]).astype(np.int32)
    parts = [np.asarray(a.env, float).reshape(2)]
    parts += [np.asarray(getattr(a, name), float).reshape(nb * size) for name, size in _REAL_FIELDS]
    parts += [np.asarray(getattr(a, name), float).reshape(m * size) for name, size in _THRUSTER_FIELDS]
    reals = np.ascontiguousarray(np.concatenate(parts))
    return np.ascontiguousarray(ints), reals


# ----------------------------------------------------------------------------------------------
# The calls


_P = c_void_p
_SIGNATURES = {
    "uvms_plant_model_init": ([_P, _P, c_int, _P, c_int], c_int),
    "uvms_plant_data_size": ([_P], ctypes.c_size_t),
    "uvms_plant_data_init": ([_P, _P, _P], None),
    "uvms_plant_advance": ([_P, _P, _P, _P, _P, c_double, c_int, _P], c_int),
    "uvms_plant_forward_dynamics": ([_P] * 7, c_int),
    "uvms_plant_inverse_dynamics": ([_P] * 8, None),
    "uvms_plant_link_force_terms": ([_P] * 5 + [c_int, c_int, _P], None),
    "uvms_plant_coriolis_forces": ([_P] * 5, None),
    "uvms_plant_mass_matrix": ([_P] * 4, None),
    "uvms_plant_velocity_terms": ([_P] * 6, None),
    "uvms_plant_configuration": ([_P] * 10, None),
    "uvms_plant_jacobians": ([_P] * 6, None),
    "uvms_plant_poses": ([_P] * 7, None),
    "uvms_plant_momenta": ([_P] * 7, None),
    "uvms_plant_rnea": ([_P] * 7, None),
    "uvms_plant_aba": ([_P] * 7, c_int),
    "uvms_joint_rotations": ([_P] * 3, None),
}
_fn: dict = {}


def _f(name: str):
    fn = _fn.get(name)
    if fn is None:
        argtypes, restype = _SIGNATURES[name]
        fn = _fn[name] = ccore.declare(name, argtypes, restype, gil=True)
    return fn


class _Buffer:
    """A float64 array allocated once, with its address."""

    __slots__ = ("a", "p")

    def __init__(self, *shape: int):
        self.a = np.zeros(shape)
        self.p = ccore.address(self.a)


class PlantCore:
    """The C model and data block of one model arrays, and the plant's evaluations on them."""

    def __init__(self, arrays, source: str = "<model>", link_names: list[str] | None = None):
        self.arrays = arrays
        self.ints, self.reals = core_buffers(arrays, source, link_names)
        self.nb, self.m = int(self.ints[0]), int(self.ints[1])
        self.n = self.nb - 1
        N, X = 6 + self.n, 13 + 2 * self.n
        self._model = _Model()
        self.m_ptr = ctypes.addressof(self._model)
        status = _f("uvms_plant_model_init")(self.m_ptr, ccore.address(self.ints), self.ints.size,
                                              ccore.address(self.reals), self.reals.size)
        if status != UVMS_OK:
            raise VehicleError(source, "model", f"refused by the compiled core (status {status})")
        self._buffer = np.zeros(_f("uvms_plant_data_size")(self.m_ptr))
        self._data = _Data()
        self.d_ptr = ctypes.addressof(self._data)
        _f("uvms_plant_data_init")(self.m_ptr, self.d_ptr, ccore.address(self._buffer))
        B = _Buffer
        self._xi, self._zeta, self._u, self._zeta_dot = B(7 + self.n), B(N), B(self.m + self.n), B(N)
        self._theta, self._td, self._water, self._x = B(max(self.n, 1)), B(max(self.n, 1)), B(6), B(X)
        self._vN, self._vN2, self._v6, self._v6b, self._v3 = B(N), B(N), B(6), B(6), B(3)
        self._NN, self._NN2, self._B = B(N, N), B(N, N), B(N, self.m + self.n)
        self._R, self._o, self._quat = B(self.nb, 3, 3), B(self.nb, 3), B(self.nb, 4)
        self._J, self._Jd = B(self.nb, 6, N), B(self.nb, 6, N)
        self._x_out = B(X)
        self._f_ext = B(self.nb, 6)
        self._E = np.ctypeslib.as_array(self._data.E, shape=(self.nb, 3, 3))  # d->E, a view
        self._advance = _f("uvms_plant_advance")

    # -- staging -------------------------------------------------------------------------------
    def _set(self, buf: _Buffer, value, name: str) -> int:
        try:
            buf.a[...] = value
        except (TypeError, ValueError):
            raise StateError(f"{name}: expected {buf.a.size} numbers (got {np.shape(value)})") from None
        return buf.p

    def _state(self, xi, zeta=None) -> tuple[int, int]:
        p_xi = self._set(self._xi, np.asarray(xi, float).reshape(-1)[: 7 + self.n], "xi")
        p_zeta = self._set(self._zeta, zeta, "zeta") if zeta is not None else self._zeta.p
        return p_xi, p_zeta

    def _theta_p(self, theta) -> int:
        if self.n == 0:
            return self._theta.p
        return self._set(self._theta, theta, "theta")

    def _water_p(self, water) -> int | None:
        if water is None:
            return None
        return self._set(self._water, np.asarray(water, float).reshape(6), "water")

    # -- evaluations ---------------------------------------------------------------------------
    def advance(self, x: np.ndarray, u: np.ndarray, water, dt: float, substeps: int) -> tuple[int, np.ndarray]:
        """(status, x after dt) of ``uvms_plant_advance``."""
        self._x.a[...] = x
        self._u.a[...] = u
        status = self._advance(self.m_ptr, self.d_ptr, self._x.p, self._u.p, self._water_p(water), dt, substeps,
                               self._x_out.p)
        return status, self._x_out.a.copy()

    def forward_dynamics(self, xi, zeta, u, water=None) -> np.ndarray:
        p_xi, p_zeta = self._state(xi, zeta)
        status = _f("uvms_plant_forward_dynamics")(self.m_ptr, self.d_ptr, p_xi, p_zeta, self._set(self._u, u, "u"),
                                                   self._water_p(water), self._vN.p)
        if status == UVMS_SINGULAR:
            raise ZeroDivisionError("forward dynamics: an articulated-body inertia is singular")
        return self._vN.a.copy() if status == UVMS_OK else np.full(self._vN.a.size, np.nan)

    def inverse_dynamics(self, xi, zeta, zeta_dot, water=None) -> np.ndarray:
        p_xi, p_zeta = self._state(xi, zeta)
        _f("uvms_plant_inverse_dynamics")(self.m_ptr, self.d_ptr, p_xi, p_zeta, self._set(self._zeta_dot, zeta_dot, "zeta_dot"),
                                          None, self._water_p(water), self._vN.p)
        return self._vN.a.copy()

    def link_force_terms(self, xi, zeta, water, damping: bool, restoring: bool) -> np.ndarray:
        p_xi, p_zeta = self._state(xi, zeta)
        _f("uvms_plant_link_force_terms")(self.m_ptr, self.d_ptr, p_xi, p_zeta, self._water_p(water), int(damping),
                                          int(restoring), self._vN.p)
        return self._vN.a.copy()

    def coriolis_forces(self, theta, zeta) -> np.ndarray:
        _f("uvms_plant_coriolis_forces")(self.m_ptr, self.d_ptr, self._theta_p(theta), self._set(self._zeta, zeta, "zeta"),
                                         self._vN.p)
        return self._vN.a.copy()

    def mass_matrix(self, theta) -> np.ndarray:
        _f("uvms_plant_mass_matrix")(self.m_ptr, self.d_ptr, self._theta_p(theta), self._NN.p)
        return self._NN.a.copy()

    def velocity_terms(self, theta, zeta, C: bool = True, D: bool = True) -> tuple[np.ndarray, np.ndarray]:
        _f("uvms_plant_velocity_terms")(self.m_ptr, self.d_ptr, self._theta_p(theta), self._set(self._zeta, zeta, "zeta"),
                                        self._NN.p if C else None, self._NN2.p if D else None)
        return (self._NN.a.copy() if C else None), (self._NN2.a.copy() if D else None)

    def configuration(self, xi, full: bool = True) -> tuple:
        """R, o, J, M, p_cg, and (``full``) g, B at xi."""
        p_xi, _ = self._state(xi)
        _f("uvms_plant_configuration")(self.m_ptr, self.d_ptr, p_xi, self._R.p, self._o.p, self._J.p, self._NN.p,
                                       self._v3.p, self._vN.p if full else None, self._B.p if full else None)
        out = (self._R.a.copy(), self._o.a.copy(), self._J.a.copy(), self._NN.a.copy(), self._v3.a.copy())
        return out + (self._vN.a.copy(), self._B.a.copy()) if full else out

    def input_matrix(self, theta) -> np.ndarray:
        self._xi.a[7:] = theta
        self._xi.a[3] = 1.0
        _f("uvms_plant_configuration")(self.m_ptr, self.d_ptr, self._xi.p, None, None, self._J.p, None, None, None,
                                       self._B.p)
        return self._B.a.copy()

    def jacobians(self, theta, theta_dot=None) -> tuple[np.ndarray, np.ndarray | None]:
        p_td = self._set(self._td, theta_dot, "theta_dot") if theta_dot is not None and self.n else self._td.p
        _f("uvms_plant_jacobians")(self.m_ptr, self.d_ptr, self._theta_p(theta), p_td, self._J.p,
                                   self._Jd.p if theta_dot is not None else None)
        return self._J.a.copy(), (self._Jd.a.copy() if theta_dot is not None else None)

    def poses(self, xi, R: bool = True, quat: bool = False, cg: bool = False) -> tuple:
        """(R, o[, quats][, cg]) at xi."""
        p_xi, _ = self._state(xi)
        _f("uvms_plant_poses")(self.m_ptr, self.d_ptr, p_xi, self._R.p, self._o.p, self._quat.p if quat else None,
                               self._v3.p if cg else None)
        out = ((self._R.a.copy(),) if R else ()) + (self._o.a.copy(),)
        return out + ((self._quat.a.copy(),) if quat else ()) + ((self._v3.a.copy(),) if cg else ())

    def centre_of_gravity(self, xi) -> np.ndarray:
        p_xi, _ = self._state(xi)
        _f("uvms_plant_poses")(self.m_ptr, self.d_ptr, p_xi, None, None, None, self._v3.p)
        return self._v3.a.copy()

    def momenta(self, xi, zeta, V_c=None, with_fluid: bool = True) -> tuple[np.ndarray, np.ndarray]:
        p_xi, p_zeta = self._state(xi, zeta)
        p_vc = self._set(self._v3, V_c, "current") if V_c is not None else None
        _f("uvms_plant_momenta")(self.m_ptr, self.d_ptr, p_xi, p_zeta, p_vc, self._v6.p,
                                 self._v6b.p if with_fluid else None)
        return self._v6.a.copy(), (self._v6b.a.copy() if with_fluid else np.zeros(6))

    def joint_rotations(self, theta) -> np.ndarray:
        """E[i], the rotation block of i_X_parent(i) (``uvms_joint_rotations``)."""
        _f("uvms_joint_rotations")(self.m_ptr, self.d_ptr, self._theta_p(theta))
        return self._E.copy()

    def rnea(self, theta, zeta, zeta_dot, f_ext=None) -> np.ndarray:
        """The generalised force that produces zeta_dot under link forces f_ext (nb x 6), still water."""
        p_f = self._set(self._f_ext, f_ext, "f_ext") if f_ext is not None else None
        _f("uvms_plant_rnea")(self.m_ptr, self.d_ptr, self._theta_p(theta), self._set(self._zeta, zeta, "zeta"),
                              self._set(self._zeta_dot, zeta_dot, "zeta_dot"), p_f, self._vN.p)
        return self._vN.a.copy()

    def aba(self, theta, zeta, tau_joint, f_ext=None) -> np.ndarray:
        """zeta_dot for joint torques tau_joint under link forces f_ext (nb x 6), still water."""
        p_f = self._set(self._f_ext, f_ext, "f_ext") if f_ext is not None else None
        p_tau = self._set(self._td, tau_joint, "tau_joint") if self.n else self._td.p
        status = _f("uvms_plant_aba")(self.m_ptr, self.d_ptr, self._theta_p(theta), self._set(self._zeta, zeta, "zeta"),
                                      p_tau, p_f, self._vN.p)
        if status == UVMS_SINGULAR:
            raise ZeroDivisionError("aba: an articulated-body inertia is singular")
        return self._vN.a.copy() if status == UVMS_OK else np.full(self._vN.a.size, np.nan)
