"""Tests of server.perception."""
