"""The ``brdfdb`` command (installed as ``brdfdb.cli``): parse, call the library, print."""
