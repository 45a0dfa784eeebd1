"""Placeholder committed by the lead so registration can list this module; its owner fills it."""


def register():
    pass


def unregister():
    pass
