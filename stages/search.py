"""Grid-search the hidden size -> search/ (body: boostnet.pipeline.graph.STAGES["search"])."""

import hydra
from omegaconf import DictConfig

from boostnet.pipeline.entry import run_checked


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    # Imported here: a command line that does not compose imports nothing heavy.
    from boostnet.pipeline.runner import main as run_stage

    run_stage("search", cfg)


if __name__ == "__main__":
    run_checked(main)  # Hydra's composition errors as one line, exit 2
