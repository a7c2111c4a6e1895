"""Test helpers: bag writers for hand-made fixtures."""
