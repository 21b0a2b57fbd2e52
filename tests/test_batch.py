"""simulate_batch: many runs in one call, integrated in C on threads, each result identical
to simulate()'s of the same parameters — bit for bit (the same chunks and tf_integrate calls,
the certificate and checks applied by the same code), on one thread and on two."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tripfinger import ConfigError, simulate, simulate_batch, table1
from tripfinger.config.params import from_dict

T_END = 1.0   # s: about 2,000 DOP853 steps per run, enough for many chunks (50 ms each)


def _runs():
    """Perturbed Table I runs (object w0 ~ N(0, 0.3 rad/s)), one that loses a contact (an
    event located in C), one stopped by an output check in Python mid-chunk (rim, "stop") and
    the two-finger hand (another library in the same batch)."""
    rng = np.random.default_rng(7)
    runs = [table1().with_values(**{"object.w0": rng.normal(0.0, 0.3, 3).round(6).tolist()})
            for _ in range(3)]
    runs.append(table1().with_values(**{"object.w0": [0.0, 0.0, 30.0]}))
    runs.append(table1().with_values(**{"checks.rim": "stop"}))
    runs.append(from_dict({}, {"model.name": "two_finger"}))
    return runs


@pytest.fixture(scope="module")
def one_by_one():
    runs = _runs()
    return runs, [simulate(P, T_END) for P in runs]


def _same(a, b) -> None:
    assert a.status == b.status and a.message == b.message
    for name in ("t", "x", "y"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.stats == b.stats and a.event == b.event and a.warnings == b.warnings
    assert dataclasses.asdict(a.certificate) == dataclasses.asdict(b.certificate)


@pytest.mark.parametrize("threads", [1, 2])
def test_batch_is_bit_identical_to_simulate(one_by_one, threads):
    runs, singles = one_by_one
    assert {r.status for r in singles} == {"success", "contact_lost", "past_rim"}
    batch = simulate_batch(runs, T_END, threads=threads)
    assert len(batch) == len(runs)
    for a, b in zip(singles, batch):
        _same(a, b)


def test_refused_runs_raise_or_take_their_place():
    """A run refused before integration (here: more samples than allowed) raises by default,
    or comes back as its exception with errors="return" while the others run."""
    bad = dataclasses.replace(table1(), t_end=1e9)
    with pytest.raises(ConfigError, match="output samples"):
        simulate_batch([table1(), bad], None)
    out = simulate_batch([dataclasses.replace(table1(), t_end=0.05), bad], None,
                         errors="return")
    assert out[0].status == "success" and out[0].t[-1] == pytest.approx(0.05, abs=1e-12)
    assert isinstance(out[1], ConfigError)


@pytest.mark.parametrize("threads", [0, -1, 1.5, True])
def test_threads_must_be_a_positive_integer(threads):
    with pytest.raises(ConfigError, match="threads"):
        simulate_batch([table1()], 0.01, threads=threads)


def test_ctrl_c_interrupts_the_runs_not_finished(one_by_one):
    """Ctrl-C while the batch runs (here raised by the progress callback, in the waiting
    thread where a SIGINT lands) stops it between chunks: finished runs are complete and
    identical to simulate()'s, the others "interrupted" with a prefix of their samples."""
    runs, singles = one_by_one
    runs, singles = runs[:3] * 2, singles[:3] * 2   # ≥ 1 s of integration on one thread

    def progress(done, total):
        raise KeyboardInterrupt

    batch = simulate_batch(runs, T_END, threads=1, progress=progress)
    statuses = [b.status for b in batch]
    assert "interrupted" in statuses
    for a, b in zip(singles, batch):
        if b.status == "interrupted":
            n = len(b.t)
            assert n < len(a.t) and np.array_equal(a.x[:n], b.x)
        else:
            _same(a, b)
