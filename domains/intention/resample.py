"""Bring (x, y) tracks of any length to the fixed length a sequence classifier needs.

How the original data set did it
--------------------------------
The LCORPP trajectories (``interposx.csv`` / ``interposy.csv``, "interpolated
positions") hold 304 samples per track, made from raw tracks of different
lengths.  The repository does not ship the script, but the numbers show the
rule, and :func:`resample` implements exactly that rule:

- sample ``k`` (``k = 0 .. L-1``) sits at raw index ``t_k = k * n / L`` of the
  ``n`` raw points, and is the linear interpolation of the two raw points around
  ``t_k``;
- where ``t_k`` runs past the last raw point (``t_k > n - 1``, which happens
  when the track is shorter than ``L``) the track is extrapolated by holding its
  last position, as ``numpy.interp`` does.

The rule can be checked wherever every raw segment holds at least three
samples (raw tracks of at most about 100 points): in 15 of the 123 rows the
samples of each segment are collinear to 1e-10 for exactly one ``n``, and
reconstructing the raw points and resampling them again gives the row back
(row 100, for example, comes from 52 raw points, and its last five samples
repeat the final position).  Longer raw tracks leave fewer than three samples
per segment, so the rule cannot be told from others there.  The test suite
checks three of the 15 rows.

At run time the original classifier saw only the last 30 of the 304 samples
(``learning.py``); :func:`last_window` takes such a window.  A track shorter than
the window is extended at its start by holding its first position, the same
hold rule as above applied at the other end, so the most recent sample stays
last.  :func:`prefix` takes the first part of a track, for the partial-trajectory
experiments.

All functions take and return ``(n, 2)`` float arrays of (x, y) positions in
time order and never modify their input.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["classifier_inputs", "last_window", "prefix", "prefix_length", "resample", "resample_all"]

FloatArray = NDArray[np.float64]


def _as_track(points: ArrayLike) -> FloatArray:
    track = np.asarray(points, dtype=np.float64)
    if track.ndim != 2 or track.shape[1] != 2:
        raise ValueError(f"a track has shape (n, 2); got shape {track.shape}")
    if track.shape[0] == 0:
        raise ValueError("a track needs at least one point; got an empty track")
    if not np.isfinite(track).all():
        raise ValueError("a track holds only finite positions; got NaN or infinity")
    return track


def _check_length(length: int) -> None:
    if isinstance(length, bool) or not isinstance(length, int | np.integer) or length < 1:
        raise ValueError(f"length is a positive integer; got {length!r}")


def resample(points: ArrayLike, length: int) -> FloatArray:
    """Resample a track to ``length`` samples, as the original LCORPP data set was built.

    Parameters
    ----------
    points
        ``(n, 2)`` positions in time order, ``n >= 1``.
    length
        Number of samples ``L`` of the result.

    Returns
    -------
    FloatArray
        ``(L, 2)``: sample ``k`` is the linear interpolation at raw index
        ``t_k = k * n / L``, holding the last point where ``t_k > n - 1``.

    Raises
    ------
    ValueError
        If ``points`` is not a non-empty finite ``(n, 2)`` array or ``length < 1``.

    Examples
    --------
    Three points to six samples: ``t = 0, 0.5, 1, 1.5, 2, 2.5``; the last sample
    lies past the last point and holds it.

    >>> resample([[0, 0], [10, 0], [10, 20]], 6).tolist()
    [[0.0, 0.0], [5.0, 0.0], [10.0, 0.0], [10.0, 10.0], [10.0, 20.0], [10.0, 20.0]]
    """
    track = _as_track(points)
    _check_length(length)
    n = track.shape[0]
    t = np.arange(length, dtype=np.float64) * n / length
    raw = np.arange(n, dtype=np.float64)
    return np.stack([np.interp(t, raw, track[:, 0]), np.interp(t, raw, track[:, 1])], axis=1)


def resample_all(tracks: list[ArrayLike], length: int) -> FloatArray:
    """Resample every track with :func:`resample` and stack them: ``(N, length, 2)``."""
    _check_length(length)
    if not tracks:
        return np.zeros((0, length, 2), dtype=np.float64)
    return np.stack([resample(track, length) for track in tracks])


def last_window(points: ArrayLike, length: int) -> FloatArray:
    """The last ``length`` samples of a track (the original run-time input was the last 30).

    A track with fewer than ``length`` points is extended at its start by
    repeating its first point, so its most recent point stays the last sample.

    Examples
    --------
    >>> last_window([[0, 0], [1, 0], [2, 0]], 2).tolist()
    [[1.0, 0.0], [2.0, 0.0]]
    >>> last_window([[0, 0], [1, 0]], 4).tolist()
    [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]
    """
    track = _as_track(points)
    _check_length(length)
    n = track.shape[0]
    if n >= length:
        return track[n - length :].copy()
    pad = np.repeat(track[:1], length - n, axis=0)
    return np.concatenate([pad, track], axis=0)


def prefix_length(n: int, fraction: float | Fraction) -> int:
    """How many of ``n`` points :func:`prefix` keeps: ``ceil(fraction * n)``, at least one.

    The product is taken exactly, with ``fraction`` read as the decimal it
    prints as (``0.07`` is 7/100): in floating point ``0.07 * 100`` is
    ``7.000000000000001``, whose ceiling kept 8 points instead of 7.  A
    :class:`fractions.Fraction` is used as it is.

    Examples
    --------
    >>> prefix_length(100, 0.07), prefix_length(304, 0.25), prefix_length(304, 1.0)
    (7, 76, 304)
    """
    if isinstance(fraction, Fraction):
        exact = fraction
    else:
        value = float(fraction)
        if not math.isfinite(value):
            raise ValueError(f"fraction lies in (0, 1]; got {fraction!r}")
        exact = Fraction(repr(value))  # the shortest decimal that reads back as `value`
    if not 0 < exact <= 1:
        raise ValueError(f"fraction lies in (0, 1]; got {fraction!r}")
    return max(1, math.ceil(exact * n))


def prefix(points: ArrayLike, fraction: float | Fraction) -> FloatArray:
    """The first ``ceil(fraction * n)`` points of a track (at least one; :func:`prefix_length`).

    Used for partial trajectories: ``fraction=0.25`` keeps the first quarter.

    Examples
    --------
    >>> prefix([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]], 0.25).tolist()
    [[0.0, 0.0], [1.0, 0.0]]
    """
    track = _as_track(points)
    return track[: prefix_length(track.shape[0], fraction)].copy()


def classifier_inputs(
    points: ArrayLike, *, length: int = 304, partial: float = 1.0, window: int = 30
) -> FloatArray:
    """What the classifier reads from each track: resample, keep a prefix, take the last window.

    The one preprocessing rule of ``kbsdm learn-intention`` and ``kbsdm
    experiment intention``: each track is resampled to ``length`` samples
    (when it has another length), cut to its first ``partial`` fraction
    (:func:`prefix`; 1 keeps all), and the last ``window`` samples of what is
    left are returned (:func:`last_window`; 0 keeps all).

    Parameters
    ----------
    points
        ``(N, L, 2)`` tracks of one length, or a list of ``(n_i, 2)`` tracks.
    """
    tracks = [_as_track(p) for p in points]
    if not 0.0 < partial <= 1.0:
        raise ValueError(f"partial lies in (0, 1]; got {partial!r}")
    if window < 0:
        raise ValueError(f"window is >= 0; got {window}")
    if any(t.shape[0] != length for t in tracks):
        tracks = list(resample_all(tracks, length))
    if partial < 1.0:
        tracks = [prefix(t, partial) for t in tracks]
    if window:
        tracks = [last_window(t, window) for t in tracks]
    elif len({t.shape[0] for t in tracks}) > 1:
        raise ValueError("tracks of different lengths need a window")
    if not tracks:
        return np.zeros((0, window or length, 2), dtype=np.float64)
    return np.stack(tracks)
