"""Rendering: the self-contained HTML page and plotting helpers (imports no study)."""
