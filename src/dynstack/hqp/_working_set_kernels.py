"""Working set and warm start of the ``active_set`` solver (numba, nopython, cached).

A row's *role* (:data:`PENDING` until its level is solved, then :data:`HARD` or
:data:`FIXED`) and *side* in the working set (:data:`INACTIVE`, :data:`AT_UPPER`,
:data:`AT_LOWER`, :data:`EQUALITY`) are int8 entries of the workspace. The warm start
guesses each level's working set from the previous call's (:func:`guess_sides`), first
without the rows x is off (:func:`drop_rows_off_bound`); :func:`hard_candidates` orders
the hard rows for the factorisation so that the leading ones of the last one are reused.
"""

from numba import njit

from dynstack._linalg_kernels import dot

INACTIVE = 0
AT_UPPER = 1
AT_LOWER = -1
EQUALITY = 2
"""Sides of a row in the working set."""

PENDING = 0
HARD = 1
FIXED = 2
"""Roles of a row: its level not solved yet; kept in its relaxed interval (a hard row);
pinned to its value at its level's optimum (a fixed row)."""


@njit(cache=True, fastmath=True)
def moving_rows_times(A, first, last, role, p, out):
    """out[:last] ← A[:last] p on the rows whose value is read again: the rows of the level
    (from ``first``) and the hard rows above it; 0 for the fixed rows (A_F p = 0 by
    construction, and their values are never read after their level)."""
    result = out[:last]
    for i in range(first):
        result[i] = dot(A[i], p) if role[i] == HARD else 0.0
    for i in range(first, last):
        result[i] = dot(A[i], p)
    return result


@njit(cache=True)
def target_violated_rows(Ax, lower, upper, tolerance, first, last, side):
    """Put the inactive rows first..last-1 that violate their interval at the bound they cross
    (the primal search needs every inactive row inside its interval)."""
    for i in range(first, last):
        if side[i] == INACTIVE:
            if Ax[i] > upper[i] + tolerance[i]:
                side[i] = AT_UPPER
            elif Ax[i] < lower[i] - tolerance[i]:
                side[i] = AT_LOWER


@njit(cache=True)
def squared_violation(values, lower, upper, first, last):
    """Σ over rows first..last-1 of the squared distance of ``values[i]`` to [l_i, u_i]."""
    total = 0.0
    for i in range(first, last):
        if values[i] > upper[i]:
            total += (values[i] - upper[i]) ** 2
        elif values[i] < lower[i]:
            total += (values[i] - lower[i]) ** 2
    return total


@njit(cache=True)
def guess_sides(warm, first, last, lower, upper, role, side):
    """The guessed working set of a level: its own inequality rows and the hard rows take
    their side of the warm start (``warm``, the previous call's activity at this level).

    A helper, not an inline loop: inline, LLVM compiled the whole warm path ~2 µs per
    level slower than the cold one for the same work."""
    for i in range(first, last):
        side[i] = _guessed_side(warm[i], lower[i], upper[i])
    for i in range(first):
        if role[i] == HARD:
            side[i] = _guessed_side(warm[i], lower[i], upper[i])


@njit(cache=True)
def _guessed_side(warm_side, lower, upper):
    """A row's side from its warm one: EQUALITY for equal bounds; a row that was an
    equality and now has an interval starts out of the working set (its bounds opened:
    kept as an equality, no dual check would ever release it)."""
    if lower == upper:
        return EQUALITY
    return INACTIVE if warm_side == EQUALITY else warm_side


@njit(cache=True)
def drop_rows_off_bound(side, role, Ax, lower, upper, hard_lower, hard_upper, tolerance,
                        first, last, final):
    """First warm trial: the guessed inequality rows that x is not on (a hard row off its
    bound that the warm start's last level had left, ``final``; a row of the level
    strictly inside its interval) are left out. Returns how many.

    A level that can hold a row at its bound or not (zero multiplier) keeps whatever the
    guess says; without this the guess of a degenerate row, once in, was passed on from
    call to call, the trial pulling x to the bound at the row's level and a lower level
    releasing it (waist: two joint-limit rows over five levels, ~25 µs a call). A hard
    row still in the working set at the end of the warm start's solve is kept: x is off
    its bound only because this level's step has not been taken yet (the force rows
    below the hand levels of the RED problems; dropping them made the first trial fail
    at two levels of every warm waist solve, one wasted step each)."""
    dropped = 0
    for i in range(last):
        s = side[i]
        if s != AT_UPPER and s != AT_LOWER:
            continue
        if i < first:
            if role[i] != HARD or final[i] == s:
                continue
            bound = hard_upper[i] if s == AT_UPPER else hard_lower[i]
            off = abs(Ax[i] - bound) > tolerance[i]
        elif s == AT_UPPER:
            off = upper[i] - Ax[i] > tolerance[i]
        else:
            off = Ax[i] - lower[i] > tolerance[i]
        if off:
            side[i] = INACTIVE
            dropped += 1
    return dropped


@njit(cache=True)
def hard_candidates(role, side, late, first, previous, n_previous, listed, candidates):
    """candidates[:count] ← the hard rows of the working set in the order they are factored
    (:func:`independent_hard_rows`): the rows of ``previous[:n_previous]`` (the list of the
    last factorisation, on the same basis; a warm trial's pass passes it, else
    n_previous = 0) in that order, then the others in index order, then the rows re-added
    right after their release (*late*). A trial's list thus starts with the rows factored
    last (those of the first trial for the whole guess, those of the level above for a
    level without fixed rows above it): their factor is reused. ``listed`` (≥ first):
    scratch flags. Returns count."""
    count = 0
    listed[:first] = False
    for c in range(n_previous):
        i = previous[c]
        if role[i] == HARD and side[i] != INACTIVE and not late[i]:
            candidates[count] = i
            listed[i] = True
            count += 1
    for i in range(first):
        if role[i] == HARD and side[i] != INACTIVE and not late[i] and not listed[i]:
            candidates[count] = i
            count += 1
    for i in range(first):
        if role[i] == HARD and side[i] != INACTIVE and late[i]:
            candidates[count] = i
            count += 1
    return count
