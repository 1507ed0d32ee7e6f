import pyibs
from pyibs.cli import main


def test_version_and_help(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert pyibs.__version__ in capsys.readouterr().out
    assert main([]) == 0
    assert "usage: pyibs" in capsys.readouterr().out


def test_api_map_lists_every_public_name():
    doc = pyibs.__doc__
    for name in pyibs.__all__:
        if not name.startswith("_"):
            assert name in doc, name


def test_the_command_line_starts_without_the_heavy_modules():
    """``pyibs --help`` and every command's start import neither matplotlib nor
    scipy.signal (0.5 s each per process, paid by every CLI call and every docs block):
    they are imported where a figure is drawn or a filter designed."""
    import subprocess
    import sys

    code = (
        "import sys, pyibs.cli.main; "
        "print(sorted(m for m in ('matplotlib', 'scipy.signal') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_console_script_runs():
    """The installed ``pyibs`` itself, in its own process (the documentation test runs its
    commands through a warm fork of the command line, ``tests/warm_cli.py``): the entry
    point pyproject.toml names starts, answers ``--version`` (argparse's, before any
    command's imports) and exits 0."""
    import os
    import shutil
    import subprocess
    import sys
    import sysconfig
    from pathlib import Path

    folders = (sysconfig.get_path("scripts"), str(Path(sys.executable).parent))
    script = shutil.which("pyibs", path=os.pathsep.join(folders))
    assert script, f"no console script pyibs in {folders}: install pyibs (README) first"
    out = subprocess.run([script, "--version"], capture_output=True, text=True, check=True)
    assert pyibs.__version__ in out.stdout
