"""What a benchmarked process costs, read from /proc."""

import os


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of process ``pid`` (from /proc/<pid>/stat)."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
