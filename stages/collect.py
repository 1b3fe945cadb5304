"""Gather a Hydra sweep folder into one table, summary and plot -> <sweep_dir>/collect/.

python -m stages.collect sweep_dir=multirun/mismatch [out=...] [dpi=100]
"""

import hydra
from omegaconf import DictConfig

from boostnet.pipeline.entry import run_checked


@hydra.main(version_base="1.3", config_path="../conf", config_name="collect")
def main(cfg: DictConfig) -> None:
    # Imported here: a command line that does not compose imports nothing heavy.
    from boostnet.pipeline.runner import collect_main
    from boostnet.report.collect import run

    collect_main(cfg, run)


if __name__ == "__main__":
    run_checked(main, "collect")  # Hydra's composition errors as one line, exit 2
