"""DAgger vs behaviour cloning (dataset=general) -> dagger/ (body: boostnet.pipeline.graph.STAGES["dagger"])."""

import hydra
from omegaconf import DictConfig

from boostnet.pipeline.runner import main as run_stage


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    run_stage("dagger", cfg)


if __name__ == "__main__":
    main()
