"""The numbers docs/README-cli.md and README show from `make simulate` (docs/numbers/cli.json,
written by docsgen/sources/cli.py from a 5 s `tripfinger simulate` and `tripfinger animate`)
against what the code computes now.

Fast: the session's 10 s Table I run cut at 5 s stands in for the CLI's 5 s run (its samples
up to 5 s agree with a 5 s run to 3e-12 in every state: only the last steps before the end
differ), fed to the source's own from_result. Slow: the whole source, through the CLI.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from docsgen.compare import assert_matches, record, stored

# The tolerances (and which numbers are measurements of the tool, not compared) are stored
# with the numbers: docsgen/sources/cli.py TOLERANCE, in cli.json. The printed text is
# compared in the slow test with its wall time masked.


def compare(measured: dict, skip=()) -> None:
    assert_matches("cli", {k: v for k, v in measured.items() if k not in skip})


def test_cli_numbers_match_the_first_5_s_of_table1(table1_run):
    from docsgen.output import Output
    from docsgen.sources import cli as source
    from tripfinger.storage import results
    from tripfinger.run.certificate import certify
    r = table1_run
    n = int(np.searchsorted(r.t, 5.0 + 1e-9))
    cut = dataclasses.replace(r, t=r.t[:n], x=r.x[:n], y=r.y[:n],
                              params=dataclasses.replace(r.params, t_end=5.0))
    Av = np.column_stack([np.ravel(cut[f"Av_{c}"]) for c in cut.model.manifest["constraints"]])
    cert = certify(*(np.ravel(a) for a in (cut["E"], cut["dE_dt"], cut.state("dissipated"))),
                   Av, np.ravel(cut.speed),
                   r.params.integrator.rtol, r.params.integrator.atol)
    summary = {"t_end": cut.params.t_end, "final": results.final_values(cut),
               "certificate": cert.to_dict()}
    out = Output("cli", Path("."), Path("."))
    source.from_result(out, cut, summary)
    assert len(out.numbers) > 20
    compare(out.numbers)


@pytest.mark.slow
def test_cli_source_reproduces_its_numbers_and_output(tmp_path):
    from docsgen.output import Output
    from docsgen.sources import cli as source
    out = Output("cli", tmp_path / "img", tmp_path / "work")
    out.img.mkdir()
    out.work.mkdir()
    source.produce(out)
    compare(out.numbers)
    assert set(out.numbers) == set(stored("cli"))
    assert sorted(out.figures) == sorted(record("cli")["figures"])
    wall = re.compile(r"in \d+(\.\d+)? s wall")
    assert wall.sub("", out.numbers["summary"]) == wall.sub("", stored("cli")["summary"])
