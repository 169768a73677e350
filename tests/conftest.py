import pytest


@pytest.fixture
def workdir(tmp_path):
    """An empty folder to run scripts from; data/ lands inside it."""
    return tmp_path
