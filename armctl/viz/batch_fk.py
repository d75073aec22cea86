"""Forward kinematics of many joint vectors at once (numpy, for pictures).

The workspace picture needs the tool position of 10^4..10^5 joint vectors; calling
``chain.fk`` in a Python loop would take seconds. :class:`BatchFK` evaluates all samples at
once on the chain's own compiled form (:meth:`ChainModel.frames_batch
<armctl.kinematics.model.ChainModel.frames_batch>`: the same local product as ``chain.fk``,
vectorised over the samples). An object that only honours the Chain contract (``fk_frames``,
no compiled ``model``) is evaluated with a plain loop: slower, always right.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from armctl.errors import KinematicsError
from armctl.kinematics.model import ChainModel

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike


class FramesChain(Protocol):
    """What :class:`BatchFK` needs of a chain: its joint count and its frames (world, m)."""

    @property
    def dof(self) -> int: ...

    def fk_frames(self, q: ArrayLike) -> np.ndarray: ...


class BatchFK:
    """Vectorised forward kinematics of a :class:`~armctl.kinematics.chain.Chain`.

    ``frames(Q)`` returns the same frames as ``chain.fk_frames(q)`` for every row of ``Q``
    (world frame, metres), ``tool(Q)`` only the TCP poses. ``exact`` is True when the batched
    path runs (a Chain), False for the plain loop.
    """

    def __init__(self, chain: FramesChain) -> None:
        self.chain = chain
        self.dof = int(chain.dof)
        model = getattr(chain, "model", None)
        self._model: ChainModel | None = model if isinstance(model, ChainModel) else None
        self.exact = self._model is not None

    def _rows(self, Q: np.ndarray) -> np.ndarray:
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[1] != self.dof:
            raise KinematicsError(f"expected {self.dof} joint values per row, got {Q.shape[1]}")
        return Q

    def frames(self, Q: np.ndarray, *, chunk: int = 50_000) -> np.ndarray:
        """All frames (n, dof+2, 4, 4), world frame, for joint vectors ``Q`` (n, dof) in SI."""
        Q = self._rows(Q)
        if self._model is None:
            if not len(Q):
                return np.empty((0, self.dof + 2, 4, 4))
            return np.stack([np.asarray(self.chain.fk_frames(q), dtype=float) for q in Q])
        parts = [self._model.frames_batch(Q[s : s + chunk]) for s in range(0, Q.shape[0], chunk)]
        return np.concatenate(parts) if parts else np.empty((0, self.dof + 2, 4, 4))

    def tool(self, Q: np.ndarray, *, chunk: int = 50_000) -> np.ndarray:
        """TCP poses (n, 4, 4), world frame (cheaper than ``frames`` when only the tool counts)."""
        Q = self._rows(Q)
        if self._model is None:
            return self.frames(Q)[:, -1]
        parts = [self._model.fk_batch(Q[s : s + chunk]) for s in range(0, Q.shape[0], chunk)]
        return np.concatenate(parts) if parts else np.empty((0, 4, 4))
