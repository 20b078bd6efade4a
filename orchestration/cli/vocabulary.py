"""One word for one thing on the command line (issue #21): ``--plant`` for the plant (a vehicle or an
FMU), ``--stop`` for the end time, the scenario positional. The old spellings (``--vehicle``,
``--duration``, ``build --scenario``) keep working for this release, with a one-line notice."""

from __future__ import annotations

import functools

import click

from uvms.common.errors import UvmsError


def spelling(dest: str, new: str) -> str:
    """The spelling the user gave the parameter ``dest`` in (``new``, or its deprecated one)."""
    return click.get_current_context().meta.get(f"spelling:{dest}", new)


def renamed(old: str, new: str, dest: str, **option):
    """Decorator: the hidden option ``old`` gives the value of the parameter ``dest`` (whose option
    or argument is now ``new``; its default must be None, applied in the command's body) and says
    once on stderr that the spelling is deprecated. Both given: a one-line error."""
    hidden = f"deprecated_{old.lstrip('-').replace('-', '_')}"

    def decorate(body):
        @functools.wraps(body)
        def command(*args, **kwargs):
            value = kwargs.pop(hidden, None)
            if value is not None:
                if kwargs.get(dest) is not None:
                    raise UvmsError(f"{old} and {new}: give {new} only ({old} is its old spelling)")
                click.echo(f"warning: {old} is deprecated, use {new} (the old spelling goes after this release)",
                           err=True)
                kwargs[dest] = value
                click.get_current_context().meta[f"spelling:{dest}"] = old  # for the command's own errors
            return body(*args, **kwargs)
        return click.option(old, hidden, hidden=True, default=None, **option)(command)
    return decorate
