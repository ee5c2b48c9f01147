"""The observer protocol of the master loop: hooks with no-op defaults (after Ecos' listeners).

Call order within one run (cosim.master.Execution.run):

    post_init(ex, t0)                    after instantiation, initialisation and the first read
    pre_step(ex, k, t_k)                 before step k: manipulators write inputs here
    post_step(ex, k + 1, t_(k+1))        after step k: the outputs of t_(k+1) are in the buffers
    post_terminate(ex, error or None)    always, also after an error (the instances are freed)

reads(plan) names the (instance, variable) outputs the observer needs after every step; the master
fetches exactly the union of those and the connection sources, one call per instance. Only the hooks a
subclass overrides are called in the loop. This module imports nothing: metrics and the theory use it
without loading fmpy.
"""
from __future__ import annotations


class Observer:
    """Hooks called by the loop; every default does nothing. Manipulators write inputs in pre_step."""

    def reads(self, plan) -> list:
        return []

    def post_init(self, ex, t: float) -> None: ...

    def pre_step(self, ex, k: int, t: float) -> None: ...

    def post_step(self, ex, k: int, t: float) -> None: ...

    def post_terminate(self, ex, error: BaseException | None) -> None: ...


def overrides(observer: Observer, hook: str) -> bool:
    """True if the observer's class overrides `hook` (the loop calls only those)."""
    return getattr(type(observer), hook) is not getattr(Observer, hook)
