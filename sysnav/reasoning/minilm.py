"""The BERT encoder of all-MiniLM-L6-v2 in plain torch: the forward pass alone, from the
model's own ``config.json`` and ``model.safetensors``.

``transformers`` runs the same model, but importing its BERT pulls in torch's distributed,
compiler and FX packages, about 3 s of a worker's start. The ops here are the ones its BERT
calls in eval mode, in the same order and with the same arguments (the embeddings summed
word, token type, then position; scaled dot-product attention with a boolean key mask, none
when nothing is padded; exact GELU; post-norm residuals), so the hidden states are the same
to the bit (``tests/test_reasoners.py`` compares them with ``transformers``' where it is
installed).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F


@dataclass(frozen=True)
class BertShape:
    hidden: int
    heads: int
    layers: int
    eps: float

    @staticmethod
    def read(path: Path) -> "BertShape":
        cfg = json.loads((path / "config.json").read_text(encoding="utf-8"))
        if cfg.get("model_type") != "bert" or cfg.get("hidden_act") != "gelu" or \
                cfg.get("position_embedding_type", "absolute") != "absolute":
            raise ValueError(f"{path}: not a BERT encoder with GELU and absolute positions")
        return BertShape(int(cfg["hidden_size"]), int(cfg["num_attention_heads"]),
                         int(cfg["num_hidden_layers"]), float(cfg["layer_norm_eps"]))


class BertEncoder:
    """Token ids and attention mask (B x L) in, last hidden states (B x L x H) out."""

    def __init__(self, path: Path) -> None:
        from safetensors.torch import load_file

        self.shape = BertShape.read(path)
        self.w: dict[str, torch.Tensor] = load_file(str(path / "model.safetensors"))
        self.head_size = self.shape.hidden // self.shape.heads
        self.scaling = self.head_size ** -0.5

    def _norm(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return F.layer_norm(x, (self.shape.hidden,), self.w[f"{name}.weight"],
                            self.w[f"{name}.bias"], self.shape.eps)

    def _linear(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return F.linear(x, self.w[f"{name}.weight"], self.w[f"{name}.bias"])

    def __call__(self, ids: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        w = self.w
        batch, length = ids.shape
        positions = torch.arange(length)[None, :]
        x = F.embedding(ids, w["embeddings.word_embeddings.weight"]) + \
            F.embedding(torch.zeros_like(ids), w["embeddings.token_type_embeddings.weight"])
        x = x + F.embedding(positions, w["embeddings.position_embeddings.weight"])
        x = self._norm(x, "embeddings.LayerNorm")
        keys = None if bool(mask.all()) else \
            mask.bool()[:, None, None, :].expand(batch, 1, length, length)
        split = (batch, length, -1, self.head_size)
        for i in range(self.shape.layers):
            p = f"encoder.layer.{i}"
            q, k, v = (self._linear(x, f"{p}.attention.self.{n}").view(*split).transpose(1, 2)
                       for n in ("query", "key", "value"))
            a = F.scaled_dot_product_attention(q, k, v, attn_mask=keys, dropout_p=0.0,
                                               scale=self.scaling, is_causal=False)
            a = a.reshape(batch, -1, length, self.head_size).transpose(1, 2).contiguous()
            a = a.reshape(batch, length, -1).contiguous()
            h = self._norm(self._linear(a, f"{p}.attention.output.dense") + x,
                           f"{p}.attention.output.LayerNorm")
            inner = F.gelu(self._linear(h, f"{p}.intermediate.dense"))
            x = self._norm(self._linear(inner, f"{p}.output.dense") + h, f"{p}.output.LayerNorm")
        return x
