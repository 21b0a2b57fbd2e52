"""`python -m derive`: regenerate generated/ from every hands/*.toml (what `make derive` runs)."""
import sys

from .model_folder import main

sys.exit(main())
