"""The joint graph: connected components, spanning trees from the ground, closing edges."""

from __future__ import annotations

from collections import deque
from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass


class UnionFind:
    """Disjoint sets of hashable items (path halving)."""

    def __init__(self, items: Iterable[Hashable]) -> None:
        """Every item in a set of its own."""
        self.parent = {item: item for item in items}

    def find(self, item: Hashable) -> Hashable:
        """The representative of ``item``'s set."""
        while self.parent[item] != item:
            self.parent[item] = self.parent[self.parent[item]]
            item = self.parent[item]
        return item

    def union(self, a: Hashable, b: Hashable) -> bool:
        """Join the sets of ``a`` and ``b``; False if they were one set already."""
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[rb] = ra
        return True


@dataclass(frozen=True)
class Edge:
    """Edge ``index`` (a joint) between nodes ``a`` and ``b``."""

    index: int
    a: Hashable
    b: Hashable


@dataclass(frozen=True)
class Tree:
    """A spanning tree from a root: ``order`` lists ``(edge, parent, child)`` in breadth-first
    order (every parent placed before its child); ``closing`` are the other edges, one
    independent cycle each; ``reached`` are the nodes connected to the root."""

    order: tuple[tuple[Edge, Hashable, Hashable], ...]
    closing: tuple[Edge, ...]
    reached: frozenset


def spanning_tree(root: Hashable, edges: Sequence[Edge], first: Sequence[Edge] = ()) -> Tree:
    """Breadth-first spanning tree from ``root``; the edges of ``first`` are taken into the tree
    before any other edge (Kruskal order), so they close a cycle only among themselves.

    ``first`` must be a subset of ``edges``; ``closing`` lists every edge left out.
    """
    nodes = {root} | {e.a for e in edges} | {e.b for e in edges}
    sets = UnionFind(nodes)
    chosen = [e for e in (*first, *[e for e in edges if e not in first]) if sets.union(e.a, e.b)]
    adjacent: dict[Hashable, list[Edge]] = {node: [] for node in nodes}
    for edge in sorted(chosen, key=lambda e: e.index):
        adjacent[edge.a].append(edge)
        adjacent[edge.b].append(edge)
    order: list[tuple[Edge, Hashable, Hashable]] = []
    reached = {root}
    queue = deque([root])
    while queue:
        node = queue.popleft()
        for edge in adjacent[node]:
            child = edge.b if edge.a == node else edge.a
            if child not in reached:
                reached.add(child)
                order.append((edge, node, child))
                queue.append(child)
    in_tree = {edge.index for edge, _, _ in order}
    closing = tuple(e for e in edges if e.index not in in_tree)
    return Tree(tuple(order), closing, frozenset(reached))


def cycle_of(edge: Edge, tree: Tree) -> tuple[int, ...]:
    """Indices of the edges of the cycle that closing ``edge`` makes with ``tree``."""
    parent = {child: (e, node) for e, node, child in tree.order}

    def path(node: Hashable) -> list[tuple[Hashable, int]]:
        """(node, edge into it) from ``node`` up to the root."""
        steps = []
        while node in parent:
            e, up = parent[node]
            steps.append((node, e.index))
            node = up
        return steps

    up_a, up_b = path(edge.a), path(edge.b)
    common = {node for node, _ in up_a} & {node for node, _ in up_b}
    return (edge.index, *(i for node, i in up_a + up_b if node not in common))
