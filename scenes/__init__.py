"""Reparto's shipped scenes, installed as package data (see reparto.framework.resources)."""
