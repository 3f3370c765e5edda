"""Hand-written forward and backward passes of the learner's MLPs, optionally in bfloat16.

``LinearStack`` runs an MLP of ``nn.Linear`` layers with ReLU between them (the bodies of
``networks.Actor`` and ``networks.Critic``) without autograd: ``forward`` keeps the activations,
``backward`` turns an output gradient into weight and bias gradients (in ``parameters()`` order) and,
where asked, an input gradient.

Precision: with ``matmul_dtype=torch.bfloat16`` every layer but the last multiplies in bfloat16, on
the CPU's AMX tiles where it has them. The normalised inputs (clipped to +-5) are then rounded to 8
significant bits, a relative 0.4 %: for the object angle about 2e-4 rad, a hundredth of the
observation noise. The last layer (Q, or the action before tanh) stays in float32, so Q keeps its
resolution; so do the master weights, the gradients handed to Adam and every loss. The bfloat16
copies of the weights are re-made by ``refresh`` after each change of the float32 weights.
"""
from __future__ import annotations

import torch
from torch import nn

MATMUL_DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16}


def bfloat16_matmul_is_fast() -> bool:
    """True where the CPU multiplies bfloat16 matrices in hardware (AMX tiles)."""
    probe = getattr(torch.cpu, "_is_amx_tile_supported", None)
    try:
        return bool(probe()) if probe is not None else False
    except RuntimeError:
        return False


def resolve_matmul_dtype(name: str) -> str:
    """'auto' -> 'bfloat16' where AMX is present, else 'float32'; other names are checked."""
    if name == "auto":
        return "bfloat16" if bfloat16_matmul_is_fast() else "float32"
    if name not in MATMUL_DTYPES:
        raise ValueError(f"matmul dtype '{name}' is not one of auto, {', '.join(MATMUL_DTYPES)}")
    return name


class LinearStack:
    def __init__(self, layers: list[nn.Linear], matmul_dtype: torch.dtype = torch.float32):
        self.layers = layers
        last = len(layers) - 1
        self.dtypes = [matmul_dtype if i < last else torch.float32 for i in range(len(layers))]
        self._weights: list[tuple[torch.Tensor, torch.Tensor]] = []
        self._ones_cache: dict[tuple[int, torch.dtype], torch.Tensor] = {}
        self.refresh()

    def refresh(self) -> None:
        """Re-read the weights (call after every optimiser or polyak step)."""
        self._weights = [
            (layer.weight, layer.bias) if dtype == torch.float32 else
            (layer.weight.detach().to(dtype), layer.bias.detach().to(dtype))
            for layer, dtype in zip(self.layers, self.dtypes)]

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """(float32 output, the input of every layer in that layer's dtype) for ``backward``."""
        inputs: list[torch.Tensor] = []
        h = x
        last = len(self.layers) - 1
        for i, ((weight, bias), dtype) in enumerate(zip(self._weights, self.dtypes)):
            h = h.to(dtype)
            inputs.append(h)
            h = torch.addmm(bias, h, weight.t())
            if i < last:
                h = h.relu_()
        return h, inputs

    def _ones(self, n: int, dtype: torch.dtype) -> torch.Tensor:
        key = (n, dtype)
        if key not in self._ones_cache:
            self._ones_cache[key] = torch.ones(1, n, dtype=dtype)
        return self._ones_cache[key]

    def output(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward(x)[0]

    def backward(self, inputs: list[torch.Tensor], grad_out: torch.Tensor,
                 weight_rows: int | None = None, input_rows: int | None = 0):
        """Backpropagate ``grad_out`` (float32, the output's shape) through ``forward``.

        Returns (float32 weight and bias gradients in ``parameters()`` order, computed from the
        first ``weight_rows`` rows (all if None), and the input gradient of the last
        ``input_rows`` rows (all if None, none if 0)).
        """
        grads: list[torch.Tensor] = []
        rows = slice(None) if weight_rows is None else slice(0, weight_rows)
        d = grad_out
        for i in range(len(self.layers) - 1, -1, -1):
            (weight, _), dtype, h_in = self._weights[i], self.dtypes[i], inputs[i]
            d = d.to(dtype)
            d_rows = d[rows]
            ones = self._ones(d_rows.shape[0], dtype)
            # bias and weight gradients as matrix products: float32 accumulation inside
            grads += [ones.mm(d_rows).float()[0], d_rows.t().mm(h_in[rows]).float()]
            if i > 0:
                # narrow outputs (Q, the action): an outer product is cheaper as a broadcast
                d = d * weight if weight.shape[0] == 1 else d.mm(weight)
                # the layer's input is the ReLU output of the layer below: its mask gates d
                d = torch.ops.aten.threshold_backward(d, h_in, 0.0)
        grads.reverse()   # -> weight0, bias0, weight1, bias1, ... as in parameters()
        if input_rows == 0:
            return grads, None
        d_in = d if input_rows is None else d[-input_rows:]
        return grads, d_in.mm(self._weights[0][0])
