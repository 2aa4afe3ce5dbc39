"""The seam between a reference class of :mod:`auv_mj.physics` and its compiled twin.

The classes here are the readable reference; :mod:`auv_mj.compiled` holds a numba twin of
each one that a run steps through (docs/performance.md, "How a twin is admitted"). The
twin never reads a private attribute: each reference class hands it what it needs through
public methods, and says itself when it holds a term its twin does not cover:

``kernel_constants()``
    The constants the twin copies when it is built (a dict of floats, tuples, arrays).
``kernel_state()`` / ``load_kernel_state(...)``
    The state the twin takes over while it steps, and gives back when Python steps on
    (classes with such state only: the plant, the pose sensor, the allocator).
``uncovered_term()``
    None when the twin covers every term of this object; else a sentence saying what it
    does not cover. The compiled side asks every part it mirrors, and a part that cannot
    answer (no such method) is not covered either; the run then steps on this Python code
    and reports why (``summary.json`` ``runs[*].stepping``).

A new term is therefore either taught to the twin (its constants added to
``kernel_constants``) or reported by ``uncovered_term``; a new attribute alone changes
nothing about how a run steps. A subclass may compute its terms otherwise, so each class
covers itself exactly (:func:`exact_type`) unless it says more.
"""

from __future__ import annotations


def exact_type(obj: object, cls: type, what: str) -> str | None:
    """None when ``obj`` is an instance of ``cls`` itself; else why the twin of ``cls``
    does not cover it (``what`` names it in the sentence, e.g. "the water")."""
    if type(obj) is cls:
        return None
    return (f"{what} is a {type(obj).__name__}, whose terms the compiled twin of "
            f"{cls.__name__} does not cover")
