"""generated/ as package data: what `make derive` writes (C sources, headers, manifests)."""
