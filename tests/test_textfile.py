"""The bounded reader's nesting check holds whatever the recursion limit: a deep file is one
ConfigError line, never a C stack overflow (derive raises the limit while it runs)."""
from __future__ import annotations

import sys

import pytest

from tripfinger import textfile
from tripfinger.derive_command import deep_recursion
from tripfinger.errors import ConfigError


@pytest.mark.parametrize("kind,text", [
    (textfile.MANIFEST, "[" * 200_000 + "]" * 200_000),
    (textfile.CONFIG, "a = " + "[" * 200_000 + "]" * 200_000),
    (textfile.CONFIG, "a = " + "{b = " * 50 + "1" + "}" * 50),
])
def test_deep_nesting_is_refused_before_parsing_even_with_a_high_recursion_limit(kind, text):
    with deep_recursion(1_000_000):
        with pytest.raises(ConfigError, match="nested deeper than"):
            textfile.parse(text, kind, "the file")


def test_brackets_inside_strings_and_comments_do_not_count():
    assert textfile.bracket_depth('a = [[1, "]]]]"], {b = 2}]  # [[[[', "toml") == 2
    assert textfile.bracket_depth('{"a": [[1, "x\\"]]]"], {"b": 2}]}', "json") == 3
    assert textfile.bracket_depth("x = '''[[[['''\ny = [1]", "toml") == 1
    assert textfile.parse('a = [[1, "[[[["]]', textfile.CONFIG, "f") == {"a": [[1, "[[[["]]}


def test_deriving_leaves_the_recursion_limit_as_it_found_it():
    before = sys.getrecursionlimit()
    with deep_recursion():
        assert sys.getrecursionlimit() >= 100_000
    assert sys.getrecursionlimit() == before
