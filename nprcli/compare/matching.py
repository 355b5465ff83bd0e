"""Which layer of one drawing is which of the other: the same name first, then the rest in
drawing order (a renamed layer is a styling difference, not missing lines)."""

from __future__ import annotations

from nprcli.compare.lines import LayerLines


def pair_layers(a: list[LayerLines], b: list[LayerLines]) -> list[tuple[LayerLines | None, LayerLines | None]]:
    """Pairs (layer of A or None, layer of B or None) covering every layer once, in A's order
    then B's leftovers."""
    free_b = list(range(len(b)))
    partner: dict[int, int] = {}
    for i, la in enumerate(a):
        j = next((j for j in free_b if b[j].name == la.name), None)
        if j is not None:
            partner[i] = j
            free_b.remove(j)
    unpaired_a = [i for i in range(len(a)) if i not in partner]
    for i, j in zip(unpaired_a, list(free_b)):
        partner[i] = j
        free_b.remove(j)
    pairs = [(la, b[partner[i]] if i in partner else None) for i, la in enumerate(a)]
    return pairs + [(None, b[j]) for j in free_b]
