"""The libraries' error about the user's data, declared apart from the CLI.

Library code (``nodeflow_capture.asm``, ``.capture``, ``.io``, ``.retarget``,
``.stereo``, ``nodeflow_viewer``) raises :class:`InputError` — an ordinary
``ValueError`` — or a subclass of it when a file, array or setting it was
given cannot be used; its message names what is wrong and where. The package
registers the class with the framework (``nodes/__init__.py``), so the node
and CLI boundary report it as a plain message with exit code 1, never as an
internal error.
"""

from __future__ import annotations


class InputError(ValueError):
    """A file, array or setting a library function cannot use; the message says why."""
