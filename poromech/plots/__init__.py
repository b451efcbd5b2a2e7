"""Figure recipes reproducing the papers' figures (matplotlib, headless)."""
