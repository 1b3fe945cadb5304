"""Gather a Hydra sweep folder into one table, summary and plot -> <sweep_dir>/collect/.

python -m stages.collect sweep_dir=multirun/mismatch [out=...] [dpi=100]
"""

import hydra
from omegaconf import DictConfig

from boostnet.pipeline.entry import check_overrides


@hydra.main(version_base="1.3", config_path="../conf", config_name="collect")
def main(cfg: DictConfig) -> None:
    # Imported here, after check_overrides: a refused command line imports nothing heavy.
    from boostnet.pipeline.runner import collect_main
    from boostnet.report.collect import run

    collect_main(cfg, run)


if __name__ == "__main__":
    check_overrides("collect")  # Hydra's composition errors as one line, exit 2
    main()
