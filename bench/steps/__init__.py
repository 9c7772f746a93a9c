"""The steps of `python -m bench run`, one module each; each has run_step(ctx) -> list[Path]."""
