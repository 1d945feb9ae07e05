"""Helpers shared by the tests (imported as ``_helpers``: pytest puts tests/ on sys.path)."""

import copy


def nested_copy(base: dict, delete: object, **changes: object) -> dict:
    """A deep copy of ``base`` with ``a__b=x`` setting data["a"]["b"]; the value ``delete``
    removes the key instead."""
    data = copy.deepcopy(base)
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        if value is delete:
            node.pop(last, None)
        else:
            node[last] = value
    return data
