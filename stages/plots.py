"""CSV plot data for dvc plots -> <paths.reports_dir>/plots/ (body: boostnet.pipeline.graph.STAGES["plots"])."""

import hydra
from omegaconf import DictConfig

from boostnet.pipeline.runner import main as run_stage


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    run_stage("plots", cfg)


if __name__ == "__main__":
    main()
