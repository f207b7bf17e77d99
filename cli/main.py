"""Entry point: the command group, and one-line errors for user mistakes (DESIGN.md, Errors)."""

from __future__ import annotations

import sys

import click

from brdfdb import __version__
from brdfdb.cli.common import DEFAULT_STORE, STORE_ENV, STORE_META, printable
from brdfdb.errors import BrdfdbError
from brdfdb.registry import ModuleRegistry
from brdfdb.sanitize import shorten
from brdfdb.store.urls import redact_passwords

#: Modules in brdfdb.cli that each define ``register(group)``.
COMMANDS = ModuleRegistry("brdfdb.cli", ("data_cmds", "model_cmds", "fit_cmds", "report_cmds", "export_cmds",
                                         "plan_cmds", "store_cmds"), "command module")

CONTEXT = {"help_option_names": ["-h", "--help"], "show_default": True, "max_content_width": 100}


@click.group(context_settings=CONTEXT)
@click.version_option(__version__, prog_name="brdfdb")
@click.option("--store", "store_path", type=click.Path(), default=None,
              help=f"SQLite store file or postgresql://USER@HOST/DB for the command (its own --store wins) "
                   f"[default: ${STORE_ENV}, else ./{DEFAULT_STORE}]")
@click.pass_context
def cli(ctx: click.Context, store_path: str | None) -> None:
    """brdfdb: measured-BRDF database, model fitting, reports and renderer export."""
    ctx.meta[STORE_META] = store_path


for _module in COMMANDS.load_all():
    _module.register(cli)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; a BrdfdbError becomes ``brdfdb: <message>`` and exit status 1."""
    try:
        status = cli.main(args=argv, prog_name="brdfdb", standalone_mode=False)
    except BrdfdbError as exc:
        click.echo(f"brdfdb: {shorten(printable(' '.join(redact_passwords(str(exc)).split())))}", err=True)
        return 1
    except click.exceptions.Abort:
        click.echo("brdfdb: aborted", err=True)
        return 1
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except BrokenPipeError:
        return 1
    except KeyboardInterrupt:
        click.echo("brdfdb: interrupted", err=True)
        return 130
    # a command that calls ctx.exit(code) returns its code here
    return status if isinstance(status, int) else 0


if __name__ == "__main__":
    sys.exit(main())
