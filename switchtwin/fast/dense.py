"""The fast path's dense output, kept as the steps' knots and sampled when asked for.

A step that holds several output samples is kept as its two ends (the knots: time,
state, rates); its samples are the cubic Hermite interpolant between them
(:func:`switchtwin.fast.wmethod.dense_samples`), made only for the states, rows or
linear combinations of states a caller reads: a result's currents and angles are
a few columns, the rails' motion at the bearers a few rows of modal shapes times the
modal coordinates (Hermite interpolation is linear in its knots, so the shapes are
applied to the knots, not to every sample).  The whole (samples x states) array is
made once, on first use, bit for bit the samples the integrator would have written.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from switchtwin.fast.wmethod import dense_samples


class DenseStates:
    """States at a trajectory's sample ``times`` (n,): row ``i`` is ``explicit[i]`` where
    ``source[i]`` is -1, else the Hermite interpolant between knots ``source[i]`` and
    ``source[i] + 1`` (``knot_t`` (K,) [s], ``knot_y`` and ``knot_f`` (K, N): states
    and rates).  ``explicit`` (n, N) receives the whole array when :meth:`full` is
    first called."""

    def __init__(self, times: NDArray, source: NDArray, explicit: NDArray, knot_t: NDArray,
                 knot_y: NDArray, knot_f: NDArray) -> None:
        self.times, self.source, self.explicit = times, source, explicit
        self.knot_t, self.knot_y, self.knot_f = knot_t, knot_y, knot_f
        self._knotted = bool(np.any(source >= 0))
        self._full = not self._knotted

    def full(self) -> NDArray:
        """(n, N) every state at every sample (made in place once, then kept)."""
        if not self._full:
            every = np.arange(self.explicit.shape[1], dtype=np.int64)
            dense_samples(self.times, self.source, self.explicit, self.knot_t, self.knot_y,
                          self.knot_f, every, self.explicit)
            self._full = True
        return self.explicit

    def columns(self, index) -> NDArray:
        """(n, C) the states ``index`` (C,) at every sample."""
        index = np.asarray(index, dtype=np.int64).ravel()
        if self._full:
            return self.explicit[:, index]
        out = np.empty((self.times.size, index.size))
        dense_samples(self.times, self.source, self.explicit, self.knot_t, self.knot_y,
                      self.knot_f, index, out)
        return out

    def rows(self, rows) -> NDArray:
        """(r, N) every state at the samples ``rows`` (r,)."""
        rows = np.asarray(rows, dtype=np.int64).ravel()
        if self._full:
            return self.explicit[rows]
        every = np.arange(self.explicit.shape[1], dtype=np.int64)
        out = np.empty((rows.size, every.size))
        dense_samples(self.times[rows], self.source[rows], self.explicit[rows], self.knot_t,
                      self.knot_y, self.knot_f, every, out)
        return out

    def project(self, columns, matrix: NDArray) -> NDArray:
        """(n, M) ``states[:, columns] @ matrix`` ((C, M); ``columns`` a slice or C state
        indices) at every sample, the matrix applied to the knots and the explicit rows,
        then interpolated (from the knots whenever there are any, so that the values do
        not depend on whether the whole array was made first: the two orders of the
        product and the interpolation differ in the last bits)."""
        if not self._knotted:
            return self.explicit[:, columns] @ matrix
        knot_y = self.knot_y[:, columns] @ matrix
        knot_f = self.knot_f[:, columns] @ matrix
        explicit = np.empty((self.times.size, matrix.shape[1]))
        alone = np.flatnonzero(self.source < 0)
        if alone.size:
            chosen = (np.arange(self.explicit.shape[1])[columns]
                      if isinstance(columns, slice) else np.asarray(columns))
            explicit[alone] = self.explicit[np.ix_(alone, chosen)] @ matrix
        dense_samples(self.times, self.source, explicit, self.knot_t, knot_y, knot_f,
                      np.arange(matrix.shape[1], dtype=np.int64), explicit)
        return explicit
