"""Fly an ErrorStateEkf through a synthetic flight and record its estimates against the truth."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.error_state_ekf import ErrorStateEkf
from synthetic_flight import Flight, attitude_error


@dataclass
class Record:
    t_out: np.ndarray          # (M,) output time [s]
    pos_err_out: np.ndarray    # (M, 3) output position - truth [m]
    vel_err_out: np.ndarray
    att_err_out: np.ndarray    # (M, 3) body attitude error of the output [rad]
    t_hor: np.ndarray          # (M,) horizon time [s]
    err_hor: np.ndarray        # (M, 15) horizon error state (estimate - truth; attitude: Log(R_est^T R_true))
    P_hor: np.ndarray          # (M, 15, 15) horizon covariance
    bias_err: np.ndarray       # (M, 6) gyro, accel bias estimate - truth at the horizon


def replay(ekf: ErrorStateEkf, flight: Flight, every: int = 25, inputs: np.ndarray | None = None) -> Record:
    """Step ``ekf`` through every exchange of ``flight`` (or through ``inputs``, a modified copy
    of its input rows); every ``every`` exchanges record output and horizon errors."""
    rows = flight.inputs if inputs is None else inputs
    dt = flight.t[1] - flight.t[0]
    sf = ekf.arrays()[0]
    P = ekf.arrays()[2]
    out = {k: [] for k in Record.__dataclass_fields__}
    for k in range(len(rows)):
        ekf.step_input(rows[k])
        if (k + 1) % every:
            continue
        i = k + 1
        xo = sf[K.S_O:K.S_O + K.X_SIZE]
        out["t_out"].append(flight.t[i])
        out["pos_err_out"].append(xo[0:3] - flight.p[i])
        out["vel_err_out"].append(xo[3:6] - flight.v[i])
        out["att_err_out"].append(-attitude_error(xo[6:10], flight.rot[i]))
        j = int(round(sf[K.S_T_HORIZON] / dt))
        xh = sf[K.S_H:K.S_H + K.X_SIZE]
        e = np.concatenate([xh[0:3] - flight.p[j], xh[3:6] - flight.v[j], -attitude_error(xh[6:10], flight.rot[j]),
                            xh[10:13] - flight.gyro_bias[j], xh[13:16] - flight.accel_bias[j]])
        out["t_hor"].append(flight.t[j])
        out["err_hor"].append(e)
        out["P_hor"].append(P.copy())
        out["bias_err"].append(e[9:15])
    return Record(**{k: np.array(v) for k, v in out.items()})


def nees(rec: Record, first: int, n: int = 3) -> np.ndarray:
    """(M,) normalised estimation error squared of error states first..first+n-1 at the horizon."""
    e = rec.err_hor[:, first:first + n]
    S = rec.P_hor[:, first:first + n, first:first + n]
    return np.einsum("ki,ki->k", e, np.linalg.solve(S, e[..., None])[..., 0])
