"""The paper's studies beyond Table I: two fingers against three (spin), gravity."""
