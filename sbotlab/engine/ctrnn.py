"""Continuous-time recurrent neural network of the paper (section 4, eq. 1).

11 inputs (I1 = GA, I2 = GG, I3..I10 = camera sectors, I11 = GS), 10 fully
connected hidden neurons, 3 outputs.  Forward Euler with dt = 0.2 s.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from sbotlab.data.genotype import GENE_RANGE, GENOTYPE_LENGTH, LAYOUT, N_HIDDEN, N_INPUTS, N_OUTPUTS  # noqa: F401

DT = 0.2

# tau = dt * 10**((g + 10) / 10): g in [-10, 10] maps log-uniformly onto
# [0.2 s, 20 s].  tau >= dt keeps the Euler leak factor dt/tau <= 1, so the
# integration never overshoots or oscillates numerically.
TAU_MIN = DT
TAU_DECADES = 2.0


class Params(NamedTuple):
    """Decoded network parameters (a JAX pytree)."""

    w_in: jnp.ndarray  # (11, 10)
    w_rec: jnp.ndarray  # (10, 10)
    w_out: jnp.ndarray  # (10, 3)
    tau: jnp.ndarray  # (10,)
    bias: jnp.ndarray  # (10,)
    out_bias: jnp.ndarray  # (3,)


def validate_genotypes(genotypes) -> np.ndarray:
    """Return genotypes as a float32 array of shape (G, 263); raise ValueError otherwise."""
    g = np.asarray(genotypes, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != GENOTYPE_LENGTH:
        raise ValueError(
            f"genotype must have {GENOTYPE_LENGTH} genes, got array of shape {np.shape(genotypes)}"
        )
    if not np.all(np.isfinite(g)):
        bad = np.argwhere(~np.isfinite(g))[0]
        raise ValueError(f"genotype holds a non-finite gene (NaN or inf) at index {tuple(int(i) for i in bad)}")
    return g.astype(np.float32)


def gene_to_tau(gene):
    """Map a gene in [-10, 10] to a decay constant in [0.2, 20] s (log-uniform)."""
    g = jnp.clip(gene, -GENE_RANGE, GENE_RANGE)
    return TAU_MIN * 10.0 ** ((g + GENE_RANGE) / (2 * GENE_RANGE) * TAU_DECADES)


def decode(genotype) -> Params:
    """Decode one genotype (263,) into Params.

    A batch of genotypes (G, 263) decodes to fields with the batch axis last,
    e.g. ``w_in`` of shape (11, 10, G): the engine keeps every batch axis
    trailing so that XLA vectorises along it.
    """
    # Slicing and reshaping copy the genes exactly, so a concrete genotype is cut up in NumPy and each part
    # copied to the device as it is: in JAX, every slice, reshape and jnp.asarray is a kernel to compile for
    # each new batch size.  Under a trace, in JAX.
    traced = isinstance(genotype, jax.core.Tracer)
    xp = jnp if traced else np
    g = xp.asarray(genotype, dtype=np.float32)
    if g.shape[-1] != GENOTYPE_LENGTH:
        raise ValueError(f"genotype must have {GENOTYPE_LENGTH} genes, got shape {g.shape}")
    lead = g.shape[:-1]
    g = xp.moveaxis(g, -1, 0)  # (263, *batch)
    parts = {}
    start = 0
    for name, shape in LAYOUT:
        size = int(np.prod(shape))
        part = g[start:start + size].reshape(shape + lead)
        parts[name] = part if traced else jax.device_put(np.ascontiguousarray(part))
        start += size
    parts["tau"] = gene_to_tau(parts["tau"])  # in JAX: its power must be XLA's, bit for bit
    return Params(**parts)


def sigmoid(x):
    """Z(x) = 1 / (1 + exp(-x))."""
    return 1.0 / (1.0 + jnp.exp(-x))


class TargetMajor(NamedTuple):
    """Params with each weight matrix stored target-major: ``w_in[i, j]`` is the weight j -> i.

    The same numbers in another memory order, for the engine's inner loop:
    with the batch axis last, the weights into one neuron then lie next to
    each other instead of one (10 x batch)-float row apart, which measured
    faster on the CPU.  ``step`` gives bitwise the same results with either form.
    """

    w_in: jnp.ndarray  # (10, 11, *B)
    w_rec: jnp.ndarray  # (10, 10, *B)
    w_out: jnp.ndarray  # (3, 10, *B)
    tau: jnp.ndarray
    bias: jnp.ndarray
    out_bias: jnp.ndarray


def target_major(params: Params) -> TargetMajor:
    """``params`` (weights source-major, batch axes trailing) with the weights target-major."""
    return TargetMajor(*(jnp.swapaxes(w, 0, 1) for w in params[:3]), *params[3:])


def _matvec(x, w, target_major_weights=False):
    """sum_j x[..., j, *B] w[j, i, *B] -> (..., i, *B), batch axes *B trailing.

    ``w`` is w[j, i] or, with ``target_major_weights``, w[i, j]; the sum is
    the same, term for term.  Unrolled multiply-adds rather than a dot: every
    robot and every output goes through the same arithmetic in the same
    order, which keeps the two robots bitwise symmetric, and with the batch
    as the last (contiguous) axis XLA vectorises it about 3x faster than a
    batched dot.
    """
    n_batch = w.ndim - 2
    axis = x.ndim - n_batch - 1
    source = 1 if target_major_weights else 0
    acc = None
    for j in range(w.shape[source]):
        # Static slices: jnp.take would add a (never taken) out-of-bounds NaN select per element.
        term = jax.lax.index_in_dim(x, j, axis, keepdims=True) * jax.lax.index_in_dim(w, j, source, keepdims=False)
        acc = term if acc is None else acc + term
    return acc


def firing(params: Params | TargetMajor, y):
    """Z(y_j + bias_j): the hidden neurons' firing rates, shaped like y."""
    return sigmoid(y + params.bias)


def step(params: Params | TargetMajor, y, inputs, dt: float = DT, firing_now=None):
    """One Euler step of eq. (1).

    Returns (y_next, outputs), outputs = Z(sum_j w_out[j, i] Z(y_next_j + bias_j) + out_bias_i).

    ``firing_now``, if given, must be ``firing(params, y)``: a loop that
    carries it from step to step computes the firing rates once per step
    instead of twice (the values are bitwise the same).  Then the result is
    (y_next, outputs, firing(params, y_next)).

    Shapes: y (..., 10, *B), inputs (..., 11, *B) with params fields (11, 10, *B)
    etc.; leading axes (the robot axis) broadcast against the parameters.
    """
    tm = isinstance(params, TargetMajor)
    carried = firing_now is not None
    if not carried:
        firing_now = firing(params, y)
    dydt = (-y + _matvec(inputs, params.w_in, tm) + _matvec(firing_now, params.w_rec, tm)) / params.tau
    y_next = y + dt * dydt
    firing_next = firing(params, y_next)
    outputs = sigmoid(_matvec(firing_next, params.w_out, tm) + params.out_bias)
    return (y_next, outputs, firing_next) if carried else (y_next, outputs)


def tau_to_gene(tau):
    """Inverse of gene_to_tau for tau in [0.2, 20] s."""
    t = np.asarray(tau, dtype=np.float64)
    return np.log10(t / TAU_MIN) / TAU_DECADES * (2 * GENE_RANGE) - GENE_RANGE


def encode(params: Params) -> np.ndarray:
    """The genotype (263,) float32 that decodes to ``params`` (one network, no batch axes).

    Handy for hand-built controllers in tests and demonstrations.
    """
    parts = []
    for name, shape in LAYOUT:
        value = np.asarray(getattr(params, name), dtype=np.float64)
        if value.shape != shape:
            raise ValueError(f"Params.{name} must have shape {shape}, got {value.shape}")
        if name == "tau":
            if np.any(value < TAU_MIN * (1 - 1e-6)) or np.any(value > TAU_MIN * 10**TAU_DECADES * (1 + 1e-6)):
                raise ValueError(f"tau must lie in [{TAU_MIN}, {TAU_MIN * 10**TAU_DECADES}] s")
            value = tau_to_gene(np.clip(value, TAU_MIN, TAU_MIN * 10**TAU_DECADES))
        parts.append(value.reshape(-1))
    return np.concatenate(parts).astype(np.float32)
