"""Plant ``p`` of a sweep: its parameter values and its noise seed, from ``p`` alone.

Plant ``p`` sits at grid point ``g = p // runs`` (the grid axes in the spec's order, the
last one varying fastest) and is random draw ``p`` of the sweep. Its streams are
:class:`numpy.random.SeedSequence` children keyed by the plant's index, the way
``SeedSequence(seed).spawn(n)[p]`` is keyed, but built directly (no spawning of the
``p - 1`` before it):

- parameter ``name``: one uniform number from ``SeedSequence(seed, spawn_key=(p, 0,
  crc32(name)))``, put through the distribution's inverse CDF; keyed by the parameter's
  name, so adding a parameter to a spec leaves the draws of the others as they were;
- noise of the loop (sensor and force noise): the seed
  ``SeedSequence(seed, spawn_key=(p, 1)).generate_state(1)[0]``, the same for every
  compensator and trajectory of the plant (common random numbers: two compensators are
  compared on the same plant and the same noise).

So a run's plant and noise depend only on the spec's seed and the plant's index: not on
the number of workers, their order or the batching.
"""

from __future__ import annotations

import zlib

import numpy as np

from .spec import SweepSpec

PARAMETER_STREAM, NOISE_STREAM = 0, 1


def parameter_uniform(seed: int, plant: int, name: str) -> float:
    """The uniform number in [0, 1) that plant ``plant`` draws ``name`` from.

    Parameters
    ----------
    seed : int
        The spec's seed.
    plant : int
        The plant's index.
    name : str
        The parameter.

    Returns
    -------
    float
        ``Generator(PCG64(SeedSequence(seed, spawn_key=(plant, 0, crc32(name))))).random()``.
    """
    key = (plant, PARAMETER_STREAM, zlib.crc32(name.encode("utf-8")))
    return float(np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key)).random())


def noise_seed(seed: int, plant: int) -> int:
    """The loop's noise seed for every run of plant ``plant``.

    Parameters
    ----------
    seed : int
        The spec's seed.
    plant : int
        The plant's index.

    Returns
    -------
    int
        In [0, 2**32).
    """
    ss = np.random.SeedSequence(seed, spawn_key=(plant, NOISE_STREAM))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def plant_values(spec: SweepSpec, plant: int) -> dict[str, float | int]:
    """The sampled parameters of plant ``plant``, in the spec's order.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    plant : int
        The plant's index, ``0 <= plant < spec.plants``.

    Returns
    -------
    dict
        Parameter name to value (an int for an integer parameter).
    """
    if not 0 <= plant < spec.plants:
        raise ValueError(f"plant must be in [0, {spec.plants - 1}], got {plant}")
    grid = spec.grid
    point: dict[str, float] = {}
    if grid:
        sizes = [len(d.values) for _, d in grid]
        index = np.unravel_index(plant // spec.runs, sizes)
        point = {name: d.values[int(i)] for (name, d), i in zip(grid, index, strict=True)}
    out: dict[str, float | int] = {}
    for name, dist in spec.uncertain:
        if dist.is_grid:
            value = point[name]
        else:
            value = float(dist.ppf(np.array([parameter_uniform(spec.seed, plant, name)]))[0])
        out[name] = round(value) if dist.integer else value
    return out
