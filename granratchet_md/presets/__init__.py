"""Embedded preset specs (package data)."""
