"""The result folder: written whole or not at all, one writer at a time, read back."""
