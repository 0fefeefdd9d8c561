"""CPU time of the finished child processes (the YADE runs), for the benchmark scripts."""

import resource


def children_cpu_s() -> float:
    """User + system CPU seconds of every child process waited for so far (take differences)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime
