"""
The NumPy forward pass of the frozen networks (primitives' actors and discriminators, meta policies): an MLP's
linear layers as ``(weight, bias)`` pairs, as PyTorch stores them, with one activation between them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

#: The activations a frozen network may use, by the name of their ``torch.nn`` class
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {"ReLU": lambda x: np.maximum(x, 0.0), "Tanh": np.tanh}


def mlp_forward(
    x: np.ndarray, layers: Sequence[tuple[np.ndarray, np.ndarray]], activation: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """
    The output of the last linear layer (no activation after it).

    :param x: inputs, shape (..., in_features)
    :param layers: ``(weight, bias)`` of each linear layer, weight of shape (out_features, in_features)
    :param activation: applied after every layer but the last (one of :data:`ACTIVATIONS`)
    """
    for w, b in layers[:-1]:
        x = activation(x @ w.T + b)
    w, b = layers[-1]
    return x @ w.T + b
