"""`python -m derive`: regenerate generated/ (what `make derive` runs)."""
import sys

from .codegen import main

sys.exit(main())
