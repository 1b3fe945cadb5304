"""Simulate the expert MPC on the training scenario -> simulate/ (body: boostnet.pipeline.graph.STAGES["simulate"])."""

import hydra
from omegaconf import DictConfig

from boostnet.pipeline.runner import main as run_stage


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    run_stage("simulate", cfg)


if __name__ == "__main__":
    main()
