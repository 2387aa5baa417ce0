"""retro from Python: simulated catches, sweeps, the arm model and the DDP plan on numpy arrays.

Every function calls the implementation the ``retro`` command uses; the results are the command's
(``retro sim --json``, ``--trace``, ``retro sweep``, ``retro model``, ``retro plan``). Bad input raises
ValueError, a failed run RuntimeError, with the message the command prints after "retro <command>: ".
See docs/howto-python.md.
"""
import numpy as np

from . import _retro

__all__ = ["Trace", "run_catch", "read_trace", "view", "sweep", "model", "plan", "adjust", "TRACE_COLUMNS", "METHODS"]

TRACE_COLUMNS = tuple(_retro.trace_columns())
METHODS = ("oracle", "multi_run_ddp", "warm_start_mpc", "retro_paper", "retro_sensitivity")


class Trace:
    """The per-tick trace of a catch: ``values`` is an (N, C) float array in the order of ``columns``
    (the CSV columns of ``retro sim --trace``); ``trace["q1"]`` is one column. ``plans`` holds the plan's
    predicted hand path (the CSV's "#plan|" lines) each time the plan in force changed, as (t_s, (K, 3)
    array). ``frame()`` gives a pandas DataFrame when pandas is importable."""

    def __init__(self, values, meta=None, plans=None):
        self.values = np.asarray(values)
        # the plan's predicted hand path each time the plan in force changed: [(t_s, (T+1, 3) array)]
        self.plans = list(plans or [])
        self.columns = TRACE_COLUMNS
        self.meta = meta or {}
        self._index = {name: i for i, name in enumerate(self.columns)}

    def __len__(self):
        return self.values.shape[0]

    def __getitem__(self, name):
        if name not in self._index:
            raise KeyError(f"{name}: not a trace column ({', '.join(self.columns)})")
        return self.values[:, self._index[name]]

    def __contains__(self, name):
        return name in self._index

    def columns_dict(self):
        """{column: 1-D array}."""
        return {name: self.values[:, i] for i, name in enumerate(self.columns)}

    def block(self, prefix, n):
        """The columns prefix1..prefixN as an (N, n) array, e.g. block("q", 7)."""
        return np.stack([self[f"{prefix}{i}"] for i in range(1, n + 1)], axis=1)

    def frame(self):
        """A pandas DataFrame of the trace (ImportError when pandas is not installed)."""
        import pandas as pd
        return pd.DataFrame(self.values, columns=list(self.columns))


def _str(path):
    return "" if path is None else str(path)


def run_catch(scenario=None, config=None, config_text=None, method=None, seed=None, throw=0, trace=True,
              trace_path=None, view_path=None):
    """One simulated catch, as ``retro sim [--scenario S] [--config C] [--method M] [--seed N] --json``.

    scenario: a scenario file (None: the config's default throw); throw: which of its throws (0-based).
    config: a config file; config_text: YAML over it (both optional: the built-in defaults).
    method: oracle | multi_run_ddp | warm_start_mpc | retro_paper | retro_sensitivity (None: the config's).
    Returns (summary, trace): summary is the dict of ``retro sim --json`` (same keys and values), trace a
    Trace (None with trace=False). trace_path / view_path also write the CSV trace / the 3D replay page.
    """
    summary, values, plans = _retro.run_catch(_str(scenario), _str(config), config_text or "", method or "",
                                              seed, int(throw), bool(trace), _str(trace_path), _str(view_path))
    return summary, (Trace(values, {"method": summary["method"], "scenario": summary["scenario"]}, plans)
                     if values is not None else None)


def read_trace(path):
    """A trace CSV written by ``retro sim --trace`` (old and new column sets) as a Trace with its meta."""
    values, meta, plans = _retro.read_trace(str(path))
    return Trace(values, meta, plans)


def view(trace_path, output, stride=10, title=""):
    """``retro view TRACE -o OUTPUT``: the 3D replay page of a trace (docs/viewer.md)."""
    _retro.view(str(trace_path), str(output), int(stride), title)


_GRID_KEYS = {"kl_threshold": "controller.kl_threshold", "eta": "planner.retro_paper.eta",
              "noise_std": "camera.noise_std_m", "horizon": "planner.horizon_steps"}


def sweep(throws=4, seed=None, methods=METHODS, kl_threshold=None, eta=None, noise_std=None, horizon=None,
          params=None, config=None, config_text=None, jobs=1):
    """``retro sweep --throws N --seed S --methods ... [--kl-threshold ...] [--eta ...] [--noise-std ...]
    [--horizon ...]`` as a list of records (dicts: the table's columns; regret against the oracle at the
    same point). params: more grid axes {"dotted.config.key": [values]}. The grid is the Cartesian
    product, the first axis slowest, in the order of ``retro sweep``."""
    import itertools
    axes = []
    for name, values in (("kl_threshold", kl_threshold), ("eta", eta), ("noise_std", noise_std),
                         ("horizon", horizon)):
        if values is not None:
            axes.append((_GRID_KEYS[name], list(values)))
    for key, values in (params or {}).items():
        axes.append((key, list(values)))
    points = [dict(zip([k for k, _ in axes], combo)) for combo in itertools.product(*[v for _, v in axes])]
    if isinstance(methods, str):
        methods = [methods]
    return _retro.sweep(_str(config), config_text or "", int(throws), seed, list(methods), points, int(jobs))


def model(q, qd=None, tau=None, qdd=None):
    """The arm model at (q, qd): FK (tcp_position, tcp_rotation, frame_positions (10, 3), frame_rotations
    (10, 3, 3)), jacobian (6x7, linear rows first), jacobian_dot_qd, mass_matrix, gravity, coriolis (C qd),
    qdd (ABA for tau), rnea_tau (inverse dynamics for qdd), friction, and the derivatives dtau_dq, dtau_dqd
    (RNEA at qdd) and dqdd_dq, dqdd_dqd, dqdd_dtau (ABA at tau). Units: rad, rad/s, N m; omitted vectors are
    zero. ValueError for a wrong shape or a non-finite element."""
    return _retro.model(q, qd, tau, qdd)


def plan(target, horizon_s, form="paper", start=None, warm_from=None, steps=50):
    """``retro plan --form F --target x,y,z --horizon-s S [--from q] [--warm-from p] [--steps T]``: the dict
    the command prints (status, cost, controls (T x 7), tcp_path ((T+1) x 3), ...)."""
    out = _retro.plan(form, target, float(horizon_s), start, warm_from, int(steps))
    out["controls"] = np.asarray(out["controls"])
    out["tcp_path"] = np.asarray(out["tcp_path"])
    return out


def adjust(target, shifted_target, horizon_s=0.6, ball_velocity=None, sigma_m=0.02, shifted_sigma_m=0.01, now_s=0.0,
           method="retro_sensitivity", start=None, config=None, config_text=None):
    """One catch plan and one RETRO adjustment: the controller's planner (T = 50, the config's planner
    settings) plans from ``start`` (default: the home pose, at rest) to a prior belief N(target,
    sigma_m^2 I) of the intercept point ``horizon_s`` ahead, then adjusts that plan in closed form
    (method retro_sensitivity or retro_paper) at ``now_s`` for the posterior N(shifted_target,
    shifted_sigma_m^2 I). Returns plan_status, adjust_status, step, tcp_path / tcp_path_adjusted ((T+1) x 3),
    tcp_final / tcp_final_adjusted, controls / controls_adjusted (T x 7, rad/s^2)."""
    out = _retro.adjust(target, shifted_target, ball_velocity, float(horizon_s), float(sigma_m),
                        float(shifted_sigma_m), float(now_s), method, start, _str(config), config_text or "")
    for key in ("tcp_path", "tcp_path_adjusted", "controls", "controls_adjusted", "tcp_final", "tcp_final_adjusted"):
        if key in out:
            out[key] = np.asarray(out[key])
    return out
