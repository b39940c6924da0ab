"""Simulated time of the lock-step loop: sample k happens at t_k = k * Te.

Every node and tool derives times and ROS stamps from (k, Te) with these functions so the same
sample always gets the same float time and the same (sec, nanosec) stamp.
"""

NS_PER_S = 1_000_000_000


def sample_time_ns(sample_time: float) -> int | None:
    """Te in integer nanoseconds when Te is a whole number of ns (e.g. 5e-5 -> 50000), else None."""
    ns = round(sample_time * 1e9)
    # 5e-5 * 1e9 is 50000.000000000007 in binary floating point: accept a relative slack of 1e-9.
    if ns > 0 and abs(ns - sample_time * 1e9) <= 1e-9 * ns:
        return ns
    return None


def time_at(k: int, sample_time: float) -> float:
    """t_k = k * Te in seconds (one multiplication, never an accumulated sum)."""
    return k * sample_time


def stamp_at(k: int, sample_time: float) -> tuple[int, int]:
    """ROS stamp (sec, nanosec) of sample k, exact integer arithmetic when Te is whole ns."""
    if k < 0:
        raise ValueError(f"sample index must be >= 0, got {k}")
    te_ns = sample_time_ns(sample_time)
    total_ns = k * te_ns if te_ns is not None else round(k * sample_time * 1e9)
    return divmod(total_ns, NS_PER_S)


def stamper(sample_time: float):  # Callable[[int], tuple[int, int]]
    """:func:`stamp_at` with Te fixed, for the per-sample path (Te in ns worked out once; k >= 0 not checked)."""
    te_ns = sample_time_ns(sample_time)
    if te_ns is None:
        return lambda k: stamp_at(k, sample_time)
    return lambda k: divmod(k * te_ns, NS_PER_S)


def sample_at(sec: int, nanosec: int, sample_time: float) -> int:
    """Inverse of :func:`stamp_at`: the sample index nearest to the stamp."""
    total_ns = sec * NS_PER_S + nanosec
    te_ns = sample_time_ns(sample_time)
    if te_ns is not None:
        return (total_ns + te_ns // 2) // te_ns
    return round(total_ns / (sample_time * 1e9))
