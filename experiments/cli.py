"""The ``circlepose`` command line."""


def main() -> None:  # replaced by the experiments package's typer app
    raise SystemExit("circlepose: CLI not built yet")
