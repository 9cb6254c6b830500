"""One colour per variant, the same in every recording, figure and run.

A run named after an estimator variant (``"spectral"``, ``"interval_excitation"``, …)
takes the colour of that variant's place in :func:`arm_clac.variants.all_variants`, so
``spectral`` is green whether it is compared with two variants or nine; other runs (Case
B's ``B.I``, Case C's ``C.I``, a ``MEMORY+LAW`` pair that is not registered on its own)
take the first colour no variant of the comparison already holds, in run order.
"""

from __future__ import annotations

from collections.abc import Sequence

RUN_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)
"""matplotlib's tab10, as 8-bit RGB."""


def color_indexes(run_names: Sequence[str]) -> dict[str, int]:
    """Run name → index into :data:`RUN_COLORS` (fixed per variant, see the module doc)."""
    from arm_clac.variants import all_variants

    registry = {name: i for i, name in enumerate(all_variants())}
    out = {n: registry[n] % len(RUN_COLORS) for n in run_names if n in registry}
    taken = set(out.values())
    free = [i for i in range(len(RUN_COLORS)) if i not in taken]
    k = 0
    for name in run_names:
        if name not in out:
            out[name] = free[k % len(free)] if free else k % len(RUN_COLORS)
            k += 1
    return {name: out[name] for name in run_names}


def run_colors(run_names: Sequence[str]) -> dict[str, tuple[int, int, int]]:
    """Run name → 8-bit RGB colour (fixed per variant)."""
    return {name: RUN_COLORS[i] for name, i in color_indexes(run_names).items()}


def run_colors_float(run_names: Sequence[str]) -> dict[str, tuple[float, float, float]]:
    """Run name → RGB colour in [0, 1] (matplotlib's form)."""
    return {n: (r / 255, g / 255, b / 255) for n, (r, g, b) in run_colors(run_names).items()}
