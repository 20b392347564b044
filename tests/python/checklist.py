"""The record of the check scripts (check_fields_h5, check_particles_h5, check_run_json): each
check prints FAIL with its message when its condition is false and is remembered, and the
script ends with one summary line and exit status 1 if any failed."""

failures = []


def check(cond, msg):
    """Records msg as a failure unless cond; returns cond."""
    if not cond:
        failures.append(msg)
        print("FAIL:", msg)
    return cond


def text(v):
    """An HDF5 string attribute (bytes or str) as str."""
    return v.decode() if isinstance(v, bytes) else str(v)


def summary(name):
    """Prints NAME: ok (or the failure count) and returns the exit status."""
    print(f"{name}: " + ("ok" if not failures else f"{len(failures)} failure(s)"))
    return 1 if failures else 0
