"""Reparto's shipped missions, installed as package data (see reparto.framework.resources)."""
