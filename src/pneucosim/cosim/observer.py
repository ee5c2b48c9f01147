"""The observer protocol of the master loop: hooks with no-op defaults (after Ecos' listeners).

Call order within one run (cosim.master.Execution.run):

    post_init(ex, t0)                    after instantiation, initialisation and the first read
    pre_step(ex, k, t_k)                 before step k: manipulators write inputs here
    post_step(ex, k + 1, t_(k+1))        after step k: the outputs of t_(k+1) are in the buffers
    post_terminate(ex, error or None)    always, also after an error (the instances are freed)

reads(plan) names the (instance, variable) outputs the observer needs after every step; the master
fetches exactly the union of those (and of watches(plan)) and the connection sources, one call per
instance. Only the hooks a subclass overrides are called in the loop.

Block mode (the compiled loop, cosim/kernel.py): the master runs blocks of steps k0 .. k1-1 in C and
calls, per block,

    pre_block(ex, block)                 before step k0: fill block.drive(ref) for every ref of drives(plan)
                                         with the values to write into that input before each step
    post_block(ex, block)                after step k1-1: block.values(ref) holds every ref of reads(plan)
                                         after each step, block.post_times their times

A block starts at every step of stops(ex) (an event's step: pre_block runs there) and ends after a
step that leaves one of watches(plan) not finite, which then comes alone in a block of its own (so an
observer that raises on it has seen every step before it). The master uses block mode only when every
observer that overrides pre_step or post_step also overrides pre_block or post_block (supports_blocks);
else it runs its Python loop and calls the per-step hooks. The arrays of a block are valid only during
the hook. This module imports nothing: metrics and the theory use it without loading fmpy.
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

    def drives(self, plan) -> list:
        return []

    def watches(self, plan) -> list:
        return []

    def stops(self, ex) -> list:
        return []

    def pre_block(self, ex, block) -> None: ...

    def post_block(self, ex, block) -> None: ...


def overrides(observer: Observer, hook: str) -> bool:
    """True if the observer's class overrides `hook` (the loop calls only those)."""
    return getattr(type(observer), hook) is not getattr(Observer, hook)


def supports_blocks(observer: Observer) -> bool:
    """True if every per-step hook the observer overrides has its block counterpart overridden too."""
    return all(overrides(observer, block) or not overrides(observer, step)
               for step, block in (("pre_step", "pre_block"), ("post_step", "post_block")))
