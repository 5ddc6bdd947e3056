"""What a local pool's forkserver loads once before it forks the workers (executors._context), so
that no worker pays it again: the modules a job needs (experiments.jobs: every solver, about 2 s)
and numba's compiler tables, which a process otherwise fills at its first compiled call (about
0.4 s: numba's registries and their imports; a worker handed its problem meets that call in its
first warm-up, where it would count in load_time). Importing this module does both; nothing else."""

from . import jobs  # noqa: F401 - imported for the workers

try:   # numba's own internals: should they move, a worker fills the tables itself at its first call
    from numba.core.registry import cpu_target
    cpu_target.target_context.refresh()
    cpu_target.typing_context.refresh()
except Exception:  # noqa: BLE001
    pass
