"""One mathtext parse per expression and process while figures are rendered to files.

matplotlib caches a mathtext parse per parser object (50 entries each), and every renderer has its
own parser: each figure's Agg canvas one, each SVG save two or three (its layout pass, the layout
engine and the print make a renderer each). Rendering the report's figures so parses the same axis
labels and titles over and over: the paper study's 16 figures parse 528 times, 83 distinct
expressions, a sixth of their drawing time. Inside :func:`shared_parses` the parsers of this
process share one cache. A parse depends only on its arguments (the expression, dpi, font
properties, antialiasing), the parser's output type and the text and mathtext rc settings read
while parsing, which the cache key holds, so a figure gets the parse its own parser would have
made and its files the same bytes (``tests/pipeline/test_figures_bytes.py``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import matplotlib as mpl
from matplotlib.mathtext import MathTextParser

#: Parses kept before the cache starts again: the paper study's report needs 83 (its labels and
#: titles at the PNG's 300 dpi and the SVG's 72), a census report a few hundred.
CACHE_SIZE = 2048

#: The rc settings a parse reads: antialiasing and hinting of the glyphs, the mathtext fonts.
KEY_RC = ("text.antialiased", "text.hinting", "text.hinting_factor",
          *sorted(k for k in mpl.rcParams if k.startswith("mathtext.")))

_cache: dict[tuple, object] = {}


@contextmanager
def shared_parses() -> Iterator[None]:
    """Within the block every :class:`matplotlib.mathtext.MathTextParser` of this process parses
    through one cache (see the module docstring)."""
    own_parse = MathTextParser.parse

    def parse(self, s, dpi=72, prop=None, *, antialiased=None):
        rc = tuple(mpl.rcParams[k] for k in KEY_RC)
        key = (self._output_type, s, dpi, None if prop is None else prop.copy(), antialiased, rc)
        if key not in _cache:
            if len(_cache) >= CACHE_SIZE:
                _cache.clear()
            _cache[key] = own_parse(self, s, dpi, prop, antialiased=antialiased)
        return _cache[key]

    MathTextParser.parse = parse
    try:
        yield
    finally:
        MathTextParser.parse = own_parse
