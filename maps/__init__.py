"""Reparto's shipped maps, installed as package data (see reparto.framework.resources)."""
