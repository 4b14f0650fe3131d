"""``python -m swift_pyg``: the ``swift-pyg`` command line."""

from .cli import main

main()
