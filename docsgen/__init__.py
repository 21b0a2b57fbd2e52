"""make docs: the numbers and figures the README and docs/ show, regenerated from runs.

Each module in docsgen/sources/ is one source: a run (or a few) of tripfinger whose
machine-readable outputs become `docs/numbers/<source>.json` and whose figures go to
docs/img/. In the markdown, a number taken from a source is written between markers,

    <!--n:table1.speed_1s:.3g-->0.161<!--/n-->

(key `<source>.<name>`, then a format), a block of program output between
`<!--block:KEY-->` and `<!--/block-->`, and a whole table of numbers between
`<!--table:KEY-->` and `<!--/table-->`: its layout (headers, cells with `{name:format}`
fields) is the source's `TABLES` (docsgen/tables.py), stored in the record beside the
numbers. `make docs` runs the sources and rewrites every marked number, block and table from
the JSON (`--render`: without running them); tests/test_docs_numbers.py fails when a marked
number or a table cell differs from the JSON it came from, when a key is missing, when a
stored number is shown nowhere, or when a decimal number outside the markers is neither
marked nor declared an input: in the markdown where it stands, `<!--inputs: 1e-8 1e-10 —
why-->` (to the end of its section) or a passage `<!--measured: why-->…<!--/measured-->`
(measurements of the tool, e.g. bench figures); per file in docs/numbers/literals.toml
(docsgen/lint.py).

Each source also declares `TOLERANCE` (docsgen/tolerance.py): how closely a fresh run must
reproduce each of its numbers, with the reason; the record stores it beside the numbers and
the tests of each area compare a fresh run with `docsgen.compare.assert_matches(source,
fresh)`, which reads it from there. docs/dev/README.md shows every source's rules (the
`<!--tolerances-->` region, rendered from the records).
Not part of the installed package: a tool of the repository, like bench/ and mutants/.
"""
