"""Shared by the whole suite: this folder is put on ``sys.path`` (pytest does so for the
folder of every conftest), so test files in subfolders can import the helpers below
and the modules beside this file (``python_loop``)."""
