"""System combination of SIMO models into one minimal MIMO model (SPEC 6.3, Eq. 5.5 - 5.14).

Stacking SIMO models (one per input) duplicates every pole they share, which leaves
uncontrollable/unobservable states in the design model. Here each model is in modal form
(:class:`~iso_core.analysis.realization.ModalModel`); a mode ``k`` found in the existing (possibly
MIMO) model 1 and in the added SIMO model 2 is merged through the SVD of its block Markov matrix
(Eq. 5.12)

    M_k = [C1k C2k; C1k A1k C2k A2k; ...; C1k A1k^3 C2k A2k^3] [B1k A1k B1k ... A1k^3 B1k; B2k ...]

whose block ``(i, j)`` is ``[C1k A1k^(i+j) B1k, C2k A2k^(i+j) B2k]``. A perfect combination has rank
``r`` (the size of the mode, 1 or 2), so the first ``r`` singular values are kept (Eq. 5.13) and
``(A, B, C)`` of the merged mode are recovered from ``O = U_S S^1/2`` and ``R = S^1/2 V_S^T`` by least
squares on their shift structure (Eq. 5.14). Rows (outputs) are scaled to comparable size and
columns (inputs) weighted so that the truncation error falls on the ground inputs rather than the
actuator inputs, which matter most for control. Modes found in only one model are kept as separate
blocks. Repeating for every further SIMO model gives the MIMO model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from iso_core.analysis.realization import ModalModel, RealizationError, modal_form

__all__ = ["CombinationError", "CombinationResult", "CombinationStep", "ModeMatch", "combine", "combine_pair",
           "merge_close_modes", "mode_distance"]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


class CombinationError(ValueError):
    """Models that cannot be combined (different outputs, clashing input names, bad options)."""


@dataclass(frozen=True)
class ModeMatch:
    """A mode shared by the two models of one combination step.

    ``residual`` is ``sigma_(r+1) / sigma_1`` of the weighted block Markov matrix: 0 for a
    perfect combination (identical pole and mode shape).
    """

    pole_1: complex
    pole_2: complex
    pole: complex
    residual: float


@dataclass(frozen=True)
class CombinationStep:
    """One step of the combination: the existing model plus one more SIMO model.

    ``n_stacked = n_1 + n_2`` states before, ``n_states`` after; ``n_combined`` states come from
    merged modes, ``n_kept_1`` / ``n_kept_2`` from modes kept from either model only.
    """

    inputs_1: tuple[str, ...]
    inputs_2: tuple[str, ...]
    n_stacked: int
    n_states: int
    n_combined: int
    n_kept_1: int
    n_kept_2: int
    matches: tuple[ModeMatch, ...]
    rejected: tuple[tuple[complex, complex], ...] = ()


@dataclass(frozen=True)
class CombinationResult:
    """The combined MIMO model and how it was obtained."""

    model: ModalModel
    steps: tuple[CombinationStep, ...]
    n_stacked: int
    """Sum of the states of the SIMO models (the stacked, non-minimal order)."""
    n_close_merged: int = 0
    """Pairs of modes closer than ``merge_tol`` merged after the steps (:func:`merge_close_modes`)."""

    @property
    def n_states(self) -> int:
        return self.model.n_states


def mode_distance(a: complex, b: complex) -> tuple[float, float]:
    """``(relative natural-frequency difference, damping-ratio difference)`` of two poles."""
    wa, wb = abs(a), abs(b)
    if wa == 0 or wb == 0:
        return (0.0 if wa == wb else np.inf), 0.0
    za, zb = -a.real / wa, -b.real / wb
    return abs(wa - wb) / np.sqrt(wa * wb), abs(za - zb)


def _scales(models: Sequence[ModalModel], f_hz: Array) -> tuple[Array, dict[str, float]]:
    """Output scales ``sigma_m`` and input scales ``tau_j`` (RMS magnitudes over ``f_hz``)."""
    tau: dict[str, float] = {}
    cols: list[Array] = []
    for m in models:
        H = m.frequency_response(f_hz)
        for j, name in enumerate(m.inputs):
            mag = np.abs(H[:, j, :])
            tau[name] = float(np.sqrt(np.mean(mag ** 2))) or 1.0
            cols.append(mag / tau[name])
    stacked = np.stack(cols)  # (inputs, p, L)
    sigma = np.sqrt(np.mean(stacked ** 2, axis=(0, 2)))
    sigma[sigma == 0] = 1.0
    return sigma, tau


def _merge_mode(A1: Array, B1: Array, C1: Array, A2: Array, B2: Array, C2: Array, wy: Array, wu: Array,
                n_markov: int, *, same_inputs: bool = False) -> tuple[Array, Array, Array, float]:
    """Eq. 5.12 - 5.14 for one shared mode (blocks of size r); returns ``(A, B, C, residual)``.

    ``same_inputs``: both blocks belong to one model (a mode split in two by a fit), so their Markov
    parameters add, ``C1 A1^k B1 + C2 A2^k B2``, instead of standing side by side.
    """
    r = A1.shape[0]
    # geometric mean of the two natural frequencies: (|det A1| |det A2|)^(1 / 2r)
    w_s = max(abs(np.linalg.det(A1)) * abs(np.linalg.det(A2)), 1e-300) ** (0.5 / r)
    # time scaled so the Markov powers stay O(1): A~ = A / w_s, B~ = B / w_s (H(s) = H~(s / w_s))
    blocks_A = (A1 / w_s, A2 / w_s)
    blocks_B = (B1 / w_s, B2 / w_s)
    blocks_C = (C1, C2)
    p = C1.shape[0]
    m = B1.shape[1] if same_inputs else B1.shape[1] + B2.shape[1]
    M = np.zeros((n_markov * p, n_markov * m))
    powers = [[np.linalg.matrix_power(Ai, k) for k in range(2 * n_markov - 1)] for Ai in blocks_A]
    for i in range(n_markov):
        for j in range(n_markov):
            # block (i, j) = [C1 A1^(i+j) B1, C2 A2^(i+j) B2], rows and columns weighted
            terms = [blocks_C[q] @ powers[q][i + j] @ blocks_B[q] for q in range(2)]
            blk = terms[0] + terms[1] if same_inputs else np.hstack(terms)
            M[i * p:(i + 1) * p, j * m:(j + 1) * m] = wy[:, None] * blk * wu[None, :]
    U, S, Vt = np.linalg.svd(M, full_matrices=False)
    residual = float(S[r] / S[0]) if len(S) > r and S[0] > 0 else 0.0
    # O = U_S S^1/2, R = S^1/2 V_S^T (first half of the singular values, Eq. 5.13)
    sq = np.sqrt(S[:r])
    Obs = U[:, :r] * sq[None, :]
    R = sq[:, None] * Vt[:r]
    # Eq. 5.14: shift structure O[p:] = O[:-p] A and R[:, m:] = A R[:, :-m], least squares in vec(A)
    O_up, O_dn = Obs[:-p], Obs[p:]
    R_lt, R_rt = R[:, :-m], R[:, m:]
    lhs = np.vstack([np.kron(np.eye(r), O_up), np.kron(R_lt.T, np.eye(r))])
    rhs = np.concatenate([O_dn.reshape(-1, order="F"), R_rt.reshape(-1, order="F")])
    A_t = np.linalg.lstsq(lhs, rhs, rcond=None)[0].reshape((r, r), order="F")
    C_t = Obs[:p] / wy[:, None]
    B_t = R[:, :m] / wu[None, :]
    return A_t * w_s, B_t * w_s, C_t, residual


def _block_form(A: Array, B: Array, C: Array, inputs: Sequence[str], outputs: Sequence[str],
                reference_input: int) -> tuple[complex, Array, Array, Array] | None:
    """Companion (modal) form of one small block; ``None`` if its poles are not one stable mode."""
    lam = np.linalg.eigvals(A)
    if np.any(lam.real >= 0):
        return None
    r = A.shape[0]
    if r == 2 and np.all(np.abs(lam.imag) < 1e-12 * np.abs(lam)):
        return None
    try:
        mm = modal_form(A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=inputs, outputs=outputs,
                        reference_input=reference_input)
    except RealizationError:
        return None
    if len(mm.blocks) != 1:
        return None
    return mm.block_pole(0), mm.A, mm.B, mm.C


def combine_pair(model_1: ModalModel, model_2: ModalModel, *, f_hz: Array, input_weights: Mapping[str, float],
                 freq_tol: float = 0.05, damping_tol: float = 0.15, real_tol: float = 0.25,
                 residual_tol: float = 0.05, n_markov: int = 4) -> tuple[ModalModel, CombinationStep]:
    """Combine ``model_2`` (usually one more SIMO model) into ``model_1`` (Eq. 5.12 - 5.14).

    Parameters
    ----------
    model_1, model_2
        Modal models with the same outputs and disjoint inputs.
    f_hz
        Frequencies over which outputs and inputs are scaled (the fitted band).
    input_weights
        Weight of each input in the block Markov matrix (actuators 1, ground smaller).
    freq_tol, damping_tol
        Two pole pairs are the same mode if their natural frequencies differ by at most
        ``freq_tol`` (relative) and their damping ratios by at most ``damping_tol`` (absolute);
        the one-to-one assignment minimises the total normalised distance.
    real_tol
        Relative tolerance for matching two real poles (they are poorly determined by a fit).
    residual_tol
        A matched pair is merged only if its weighted block Markov matrix is numerically of rank
        ``r``: ``sigma_(r+1) / sigma_1 <= residual_tol`` (else the two modes are not the same mode
        for these inputs, e.g. a heavily damped pair standing in for different real poles, and
        both are kept).
    n_markov
        Number of block rows/columns of the Markov matrix (4 in Eq. 5.12).
    """
    if model_1.outputs != model_2.outputs:
        raise CombinationError(f"models have different outputs: {model_1.outputs} vs {model_2.outputs}")
    clash = set(model_1.inputs) & set(model_2.inputs)
    if clash:
        raise CombinationError(f"both models have input(s) {sorted(clash)}")
    missing = [s for s in (*model_1.inputs, *model_2.inputs) if s not in input_weights]
    if missing:
        raise CombinationError(f"no weight for input(s) {missing}")
    if not (freq_tol >= 0 and damping_tol >= 0 and real_tol >= 0 and n_markov >= 2):
        raise CombinationError("tolerances must be >= 0 and n_markov >= 2")
    inputs = (*model_1.inputs, *model_2.inputs)
    m1, m2 = len(model_1.inputs), len(model_2.inputs)
    sigma, tau = _scales([model_1, model_2], np.asarray(f_hz, dtype=float))
    wy = 1.0 / sigma
    wu = np.array([float(input_weights[s]) / tau[s] for s in inputs])
    if np.any(~np.isfinite(wu)) or np.any(wu <= 0):
        raise CombinationError("input weights must be positive")

    # ---- one-to-one matching of modes of equal block size
    k1, k2 = len(model_1.blocks), len(model_2.blocks)
    cost = np.full((k1, k2), 1e6)
    for i in range(k1):
        pi, si = model_1.block_pole(i), model_1.blocks[i][1]
        for j in range(k2):
            pj, sj = model_2.block_pole(j), model_2.blocks[j][1]
            if si != sj:
                continue
            if si == 1:
                d = abs(pi - pj) / np.sqrt(abs(pi) * abs(pj)) if pi * pj != 0 else np.inf
                if d <= real_tol:
                    cost[i, j] = (d / max(real_tol, 1e-300)) ** 2
            else:
                df, dz = mode_distance(pi, pj)
                if df <= freq_tol and dz <= damping_tol:
                    cost[i, j] = (df / max(freq_tol, 1e-300)) ** 2 + (dz / max(damping_tol, 1e-300)) ** 2
    pairs: list[tuple[int, int]] = []
    if k1 and k2:
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        pairs = [(int(i), int(j)) for i, j in zip(rows, cols, strict=True) if cost[i, j] < 1e6]

    blocks: list[tuple[complex, Array, Array, Array]] = []  # (pole, A, B (all inputs), C)
    matches: list[ModeMatch] = []
    rejected: list[tuple[complex, complex]] = []
    used1: set[int] = set()
    used2: set[int] = set()
    ref = 0  # the first input of model 1 (an actuator when the actuator models come first)
    for i, j in pairs:
        s1, s2 = model_1.block_slice(i), model_2.block_slice(j)
        A, B, C, res = _merge_mode(model_1.A[s1, s1], model_1.B[s1], model_1.C[:, s1],
                                   model_2.A[s2, s2], model_2.B[s2], model_2.C[:, s2], wy, wu, n_markov)
        formed = _block_form(A, B, C, inputs, model_1.outputs, ref) if res <= residual_tol else None
        if formed is None:
            rejected.append((model_1.block_pole(i), model_2.block_pole(j)))
            continue
        blocks.append(formed)
        matches.append(ModeMatch(pole_1=model_1.block_pole(i), pole_2=model_2.block_pole(j), pole=formed[0],
                                 residual=res))
        used1.add(i)
        used2.add(j)
    n_comb = sum(b[1].shape[0] for b in blocks)
    kept1 = kept2 = 0
    for i in range(k1):
        if i in used1:
            continue
        s = model_1.block_slice(i)
        B = np.hstack([model_1.B[s], np.zeros((s.stop - s.start, m2))])
        blocks.append((model_1.block_pole(i), model_1.A[s, s], B, model_1.C[:, s]))
        kept1 += s.stop - s.start
    for j in range(k2):
        if j in used2:
            continue
        s = model_2.block_slice(j)
        B = np.hstack([np.zeros((s.stop - s.start, m1)), model_2.B[s]])
        blocks.append((model_2.block_pole(j), model_2.A[s, s], B, model_2.C[:, s]))
        kept2 += s.stop - s.start
    model = _assemble(blocks, np.hstack([model_1.D, model_2.D]), inputs, model_1.outputs)
    step = CombinationStep(inputs_1=model_1.inputs, inputs_2=model_2.inputs,
                           n_stacked=model_1.n_states + model_2.n_states, n_states=model.n_states,
                           n_combined=n_comb, n_kept_1=kept1, n_kept_2=kept2, matches=tuple(matches),
                           rejected=tuple(rejected))
    return model, step


def _assemble(blocks: Sequence[tuple[complex, Array, Array, Array]], D: Array, inputs: Sequence[str],
              outputs: Sequence[str]) -> ModalModel:
    order = sorted(range(len(blocks)), key=lambda k: (abs(blocks[k][0]), blocks[k][0].imag))
    n = sum(blocks[k][1].shape[0] for k in order)
    A = np.zeros((n, n))
    B = np.zeros((n, len(inputs)))
    C = np.zeros((len(outputs), n))
    layout: list[tuple[int, int]] = []
    i0 = 0
    for k in order:
        _, Ak, Bk, Ck = blocks[k]
        r = Ak.shape[0]
        A[i0:i0 + r, i0:i0 + r] = Ak
        B[i0:i0 + r] = Bk
        C[:, i0:i0 + r] = Ck
        layout.append((i0, r))
        i0 += r
    return ModalModel(A=A, B=B, C=C, D=D, blocks=tuple(layout), inputs=tuple(inputs), outputs=tuple(outputs))


def merge_close_modes(model: ModalModel, *, f_hz: Array, input_weights: Mapping[str, float], tol: float = 0.02,
                      residual_tol: float = 0.05, n_markov: int = 4) -> tuple[ModalModel, int]:
    """Merge pairs of modes of one model closer than ``tol`` (relative pole distance), e.g. a mode
    that a SIMO fit split in two, by the same SVD of their (summed) block Markov matrix.

    Returns the model and the number of merges. A pair whose truncation residual exceeds
    ``residual_tol`` (two genuinely different modes) is left alone.
    """
    merges = 0
    sigma, tau = _scales([model], np.asarray(f_hz, dtype=float))
    wy = 1.0 / sigma
    wu = np.array([float(input_weights[s]) / tau[s] for s in model.inputs])
    skip: set[tuple[int, int]] = set()
    while True:
        poles = model.block_poles()
        best: tuple[float, int, int] | None = None
        for i in range(len(poles)):
            for j in range(i + 1, len(poles)):
                if model.blocks[i][1] != model.blocks[j][1] or (i, j) in skip:
                    continue
                d = abs(poles[i] - poles[j]) / np.sqrt(abs(poles[i]) * abs(poles[j]))
                if d < tol and (best is None or d < best[0]):
                    best = (d, i, j)
        if best is None:
            return model, merges
        _, i, j = best
        si, sj = model.block_slice(i), model.block_slice(j)
        A, B, C, res = _merge_mode(model.A[si, si], model.B[si], model.C[:, si], model.A[sj, sj], model.B[sj],
                                   model.C[:, sj], wy, wu, n_markov, same_inputs=True)
        formed = _block_form(A, B, C, model.inputs, model.outputs, 0) if res <= residual_tol else None
        if formed is None:
            skip.add((i, j))
            continue
        blocks = [formed] + [(model.block_pole(k), model.A[model.block_slice(k), model.block_slice(k)],
                              model.B[model.block_slice(k)], model.C[:, model.block_slice(k)])
                             for k in range(len(model.blocks)) if k not in (i, j)]
        model = _assemble(blocks, model.D, model.inputs, model.outputs)
        skip = set()
        merges += 1


def combine(models: Sequence[ModalModel], *, f_hz: Array, input_weights: Mapping[str, float],
            freq_tol: float = 0.05, damping_tol: float = 0.15, real_tol: float = 0.25,
            residual_tol: float = 0.05, merge_tol: float = 0.02, n_markov: int = 4) -> CombinationResult:
    """Combine SIMO models one after the other into one MIMO model (SPEC 6.3).

    Put the actuator models first (their modes define the combined model, the ground model is
    merged into it last). Options as :func:`combine_pair`; afterwards, modes of the result closer
    than ``merge_tol`` (a mode a fit split in two) are merged by :func:`merge_close_modes`.
    """
    if not models:
        raise CombinationError("no models to combine")
    current = models[0]
    steps: list[CombinationStep] = []
    for nxt in models[1:]:
        current, step = combine_pair(current, nxt, f_hz=f_hz, input_weights=input_weights, freq_tol=freq_tol,
                                     damping_tol=damping_tol, real_tol=real_tol, residual_tol=residual_tol,
                                     n_markov=n_markov)
        steps.append(step)
    merged = 0
    if merge_tol > 0:
        current, merged = merge_close_modes(current, f_hz=f_hz, input_weights=input_weights, tol=merge_tol,
                                            residual_tol=residual_tol, n_markov=n_markov)
    return CombinationResult(model=current, steps=tuple(steps), n_stacked=sum(m.n_states for m in models),
                             n_close_merged=merged)
