from swift_pyg.config import load_config


def test_caps_are_one_set_of_overrides_from_the_command_line_arguments():
    import argparse

    from swift_pyg.config import max_time
    from swift_pyg.runs.caps import CAPS, QUICK_BATCHES, QUICK_CAPS, add_cap_arguments, caps

    p = argparse.ArgumentParser()
    add_cap_arguments(p)
    args = p.parse_args(["--max-epochs", "7"])
    limits = caps(args.max_minutes, args.max_epochs, args.patience)
    assert limits == caps(CAPS["max_minutes"], 7, CAPS["patience"])
    assert f"trainer.max_time={max_time(CAPS['max_minutes'])}" in limits
    quick = caps(max_epochs=7, quick=True)
    assert f"trainer.max_epochs={QUICK_CAPS['max_epochs']}" in quick and "optim.schedule=plateau" in quick
    assert f"trainer.limit_train_batches={QUICK_BATCHES['limit_train_batches']}" in quick
    assert not any("limit_" in o for o in limits)  # full runs see every batch
    config = load_config(None, limits)
    assert config["trainer"]["max_epochs"] == 7 and config["trainer"]["patience"] == CAPS["patience"]
