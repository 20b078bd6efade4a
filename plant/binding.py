"""The plant's C core (plant/core/plant.h) bound to Python: a model's ints/reals buffers, built and
checked from its arrays, and one ``PlantCore`` per model holding the C model, its data block and
the staging arrays of every call (so a model's evaluations are not for concurrent use by several
threads).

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
_DATA_FIELDS = ("E", "gl", "v", "vJ", "f", "a", "fr", "c", "IA", "pA", "U", "Dd", "uu", "Ia", "R", "o", "J",
                "Jd", "W", "W2", "flags", "rc", "cs", "cs0", "thr_w", "zeta_r", "acc", "xr", "xs", "k")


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
# the op codes of uvms_plant_call (plant.h)
CALL_ADVANCE, CALL_FORWARD_DYNAMICS, CALL_INVERSE_DYNAMICS, CALL_MASS_MATRIX, CALL_CONFIGURATION = 0, 1, 2, 3, 4
CALL_VELOCITY_TERMS, CALL_POSES, CALL_MOMENTA = 5, 6, 7
_fn: dict = {}


def _f(name: str):
    fn = _fn.get(name)
    if fn is None:
        argtypes, restype = _SIGNATURES[name]
        fn = _fn[name] = ccore.declare(name, argtypes, restype, gil=True)
    return fn


def _raw_call():
    """uvms_plant_call with its result type only: its two arguments are passed prepared (``_prepare``)."""
    fn = _fn.get("raw uvms_plant_call")
    if fn is None:
        fn = _fn["raw uvms_plant_call"] = ccore.declare("uvms_plant_call", None, c_int, gil=True)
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
        self._step, self._zeros_N = B(2), B(N)
        # the staging arrays the hot calls write, as plain attributes
        self._nxi, self._xi_a, self._zeta_a, self._u_a = 7 + self.n, self._xi.a, self._zeta.a, self._u.a
        self._u_thr, self._u_joint = self._u.a[: self.m], self._u.a[self.m:]  # views: [...] = is cheaper than a slice
        self._theta_a, self._water23, self._vN_a, self._NN_a = self._theta.a[: self.n], self._water.a.reshape(2, 3), \
            self._vN.a, self._NN.a
        self._call, self._vectors, self._prepared = _raw_call(), [], {}
        m_p, d_p = self.m_ptr, self.d_ptr
        xi, zeta, u, zd, th, w = self._xi.p, self._zeta.p, self._u.p, self._zeta_dot.p, self._theta.p, self._water.p
        vN, NN, NN2, R, o, J, v3 = self._vN.p, self._NN.p, self._NN2.p, self._R.p, self._o.p, self._J.p, self._v3.p
        P = self._prepare
        self._c_fd = {False: P(CALL_FORWARD_DYNAMICS, m_p, d_p, xi, zeta, u, None, vN),
                      True: P(CALL_FORWARD_DYNAMICS, m_p, d_p, xi, zeta, u, w, vN)}
        self._c_id = {False: P(CALL_INVERSE_DYNAMICS, m_p, d_p, xi, zeta, zd, None, None, vN),
                      True: P(CALL_INVERSE_DYNAMICS, m_p, d_p, xi, zeta, zd, None, w, vN)}
        self._c_bias = {False: P(CALL_INVERSE_DYNAMICS, m_p, d_p, xi, zeta, self._zeros_N.p, None, None, vN),
                        True: P(CALL_INVERSE_DYNAMICS, m_p, d_p, xi, zeta, self._zeros_N.p, None, w, vN)}
        self._c_mass = P(CALL_MASS_MATRIX, m_p, d_p, th, NN)
        self._c_config = {True: P(CALL_CONFIGURATION, m_p, d_p, xi, R, o, J, NN, v3, vN, self._B.p),
                          False: P(CALL_CONFIGURATION, m_p, d_p, xi, R, o, J, NN, v3, None, None)}
        self._c_velocity = {(True, True): P(CALL_VELOCITY_TERMS, m_p, d_p, th, zeta, NN, NN2),
                            (True, False): P(CALL_VELOCITY_TERMS, m_p, d_p, th, zeta, NN, None),
                            (False, True): P(CALL_VELOCITY_TERMS, m_p, d_p, th, zeta, None, NN2)}
        self._c_poses = {"Ro": P(CALL_POSES, m_p, d_p, xi, R, o, None, None),
                         "signals": P(CALL_POSES, m_p, d_p, xi, None, o, self._quat.p, v3),
                         "cg": P(CALL_POSES, m_p, d_p, xi, None, None, None, v3)}
        self._c_momenta = {(vc, fl): P(CALL_MOMENTA, m_p, d_p, xi, zeta, v3 if vc else None, self._v6.p,
                                       self._v6b.p if fl else None) for vc in (False, True) for fl in (False, True)}

    def _prepare(self, op: int, *pointers) -> tuple[int, c_void_p]:
        """(op, the argument vector's address) for ``uvms_plant_call``, as ctypes passes them without
        conversion (the call is declared without argtypes: an int and a c_void_p go through as they are);
        the vector is kept alive here."""
        vector = (c_void_p * len(pointers))(*pointers)
        self._vectors.append(vector)
        return op, c_void_p(ctypes.addressof(vector))

    # -- staging -------------------------------------------------------------------------------
    def _set(self, buf: _Buffer, value, name: str) -> int:
        try:
            buf.a[...] = value
        except (TypeError, ValueError):
            raise StateError(f"{name}: expected {buf.a.size} numbers (got {np.shape(value)})") from None
        return buf.p

    def _state(self, xi, zeta=None) -> tuple[int, int]:
        self._stage(xi, zeta, None)
        return self._xi.p, self._zeta.p

    def _stage(self, xi, zeta, water) -> bool:
        """xi, zeta (None: kept) and water (None: still) into the staging arrays; whether there is water."""
        try:
            if len(xi) > self._nxi:  # a longer vector (the whole state): its configuration, as the kernels took it
                xi = xi[: self._nxi]
            self._xi_a[...] = xi
            if zeta is not None:
                self._zeta_a[...] = zeta
            if water is None:
                return False
            self._water23[...] = water
            return True
        except (TypeError, ValueError):
            raise StateError(f"expected xi ({7 + self.n}), zeta ({6 + self.n}) and water (2 x 3) (got shapes "
                             f"{np.shape(xi)}, {np.shape(zeta)}, {np.shape(water)})") from None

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

    # The plant's interval (Plant.advance), in as few Python operations as possible: the inputs are set
    # into the staging arrays, the state is advanced from x (or, x None, from the last result: the next
    # piece of a current profile) into ``_x_out``, and ``state_out`` copies it.
    def set_inputs(self, tau_thr: np.ndarray, tau_joint: np.ndarray) -> None:
        self._u_thr[...] = tau_thr
        self._u_joint[...] = tau_joint

    def advance_state(self, x: np.ndarray | None, water_p: int | None, dt: float, substeps: int) -> int:
        """The status of ``uvms_plant_advance`` from x; water_p: the address of [V_c; a_c], or None."""
        self._x.a[...] = x if x is not None else self._x_out.a
        step = self._step.a
        step[0], step[1] = dt, substeps
        call = self._prepared.get(water_p)
        if call is None:  # one vector per water buffer (a plant's own); a few kept, not one per plant ever made
            if len(self._prepared) >= 16:
                self._prepared.clear()
            vector = (c_void_p * 7)(self.m_ptr, self.d_ptr, self._x.p, self._u.p, water_p, self._x_out.p,
                                    self._step.p)
            call = self._prepared[water_p] = (CALL_ADVANCE, c_void_p(ctypes.addressof(vector)), vector)
        return self._call(call[0], call[1])

    def prepare_advance(self, x: np.ndarray, water_p: int | None, x_out: np.ndarray, step: np.ndarray) -> tuple:
        """A prepared ``uvms_plant_advance`` from the caller's x into its x_out, step = [dt, substeps] (arrays
        the caller keeps, read at each ``call``); the inputs are the staging u (``set_inputs``)."""
        vector = (c_void_p * 7)(self.m_ptr, self.d_ptr, ccore.address(x), self._u.p, water_p, ccore.address(x_out),
                                ccore.address(step))
        return CALL_ADVANCE, c_void_p(ctypes.addressof(vector)), vector, x, x_out, step

    def call(self, prepared: tuple) -> int:
        """The status of a prepared call."""
        return self._call(prepared[0], prepared[1])

    def state_out(self) -> np.ndarray:
        return self._x_out.a.copy()

    def forward_dynamics(self, xi, zeta, u, water=None) -> np.ndarray:
        current = self._stage(xi, zeta, water)
        try:
            self._u_a[...] = u
        except (TypeError, ValueError):
            raise StateError(f"u: expected {self.m + self.n} numbers (got {np.shape(u)})") from None
        op, args = self._c_fd[current]
        status = self._call(op, args)
        if status == UVMS_OK:
            return self._vN_a.copy()
        if status == UVMS_SINGULAR:
            raise ZeroDivisionError("forward dynamics: an articulated-body inertia is singular")
        return np.full(self._vN_a.size, np.nan)

    def inverse_dynamics(self, xi, zeta, zeta_dot, water=None) -> np.ndarray:
        current = self._stage(xi, zeta, water)
        self._set(self._zeta_dot, zeta_dot, "zeta_dot")
        self._call(*self._c_id[current])
        return self._vN.a.copy()

    def bias_forces(self, xi, zeta, water=None) -> np.ndarray:
        """inverse_dynamics at zero acceleration: C zeta + D zeta + g (in the water's frame)."""
        op, args = self._c_bias[self._stage(xi, zeta, water)]
        self._call(op, args)
        return self._vN_a.copy()

    def link_force_terms(self, xi, zeta, water, damping: bool, restoring: bool) -> np.ndarray:
        p_xi, p_zeta = self._state(xi, zeta)
        _f("uvms_plant_link_force_terms")(self.m_ptr, self.d_ptr, p_xi, p_zeta, self._water_p(water), int(damping),
                                          int(restoring), self._vN.p)
        return self._vN.a.copy()

    def coriolis_forces(self, theta, zeta) -> np.ndarray:
        _f("uvms_plant_coriolis_forces")(self.m_ptr, self.d_ptr, self._theta_p(theta),
                                         self._set(self._zeta, zeta, "zeta"),
                                         self._vN.p)
        return self._vN.a.copy()

    def mass_matrix(self, theta) -> np.ndarray:
        try:
            self._theta_a[...] = theta
        except (TypeError, ValueError):
            raise StateError(f"theta: expected {self.n} numbers (got {np.shape(theta)})") from None
        op, args = self._c_mass
        self._call(op, args)
        return self._NN_a.copy()

    def velocity_terms(self, theta, zeta, C: bool = True, D: bool = True) -> tuple[np.ndarray, np.ndarray]:
        if self.n:
            self._set(self._theta, theta, "theta")
        self._set(self._zeta, zeta, "zeta")
        self._call(*self._c_velocity[C, D])
        return (self._NN.a.copy() if C else None), (self._NN2.a.copy() if D else None)

    def configuration(self, xi, full: bool = True) -> tuple:
        """R, o, J, M, p_cg, and (``full``) g, B at xi."""
        self._stage(xi, None, None)
        self._call(*self._c_config[full])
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

    def poses(self, xi, signals: bool = False) -> tuple:
        """(R, o) at xi, or with ``signals`` (o, the links' quaternions, the CG)."""
        self._stage(xi, None, None)
        if signals:  # the plant's published poses: o, the quaternions and the CG
            self._call(*self._c_poses["signals"])
            return self._o.a.copy(), self._quat.a.copy(), self._v3.a.copy()
        self._call(*self._c_poses["Ro"])
        return self._R.a.copy(), self._o.a.copy()

    def centre_of_gravity(self, xi) -> np.ndarray:
        self._stage(xi, None, None)
        self._call(*self._c_poses["cg"])
        return self._v3.a.copy()

    def momenta(self, xi, zeta, V_c=None, with_fluid: bool = True) -> tuple[np.ndarray, np.ndarray]:
        self._stage(xi, zeta, None)
        if V_c is not None:
            self._set(self._v3, V_c, "current")
        self._call(*self._c_momenta[V_c is not None, bool(with_fluid)])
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
