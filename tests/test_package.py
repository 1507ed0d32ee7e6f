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
