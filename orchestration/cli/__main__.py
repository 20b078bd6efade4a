"""``python -m uvms.orchestration.cli``: as ``uvms-cosim`` (the signal handlers were installed when the
package was imported, orchestration.entry)."""

from uvms.orchestration.cli import _end, main

_end(main())
