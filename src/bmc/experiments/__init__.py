"""The paper's experimental setup and the pipelines that reproduce it."""
