"""Root conftest: collects test_cases/*.yaml as pytest items (see harness.pytest_plugin)."""

pytest_plugins = ["harness.pytest_plugin"]
