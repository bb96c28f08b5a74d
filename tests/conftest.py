"""Shared fixtures: FMUs are built for real (CasADi → gcc) once per test session."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def fresh_fmu_cache(tmp_path_factory):
    """Every session builds its FMUs from scratch into its own cache."""
    os.environ["FLEXCOSIM_CACHE"] = str(tmp_path_factory.mktemp("fmu-cache"))


@pytest.fixture(scope="session")
def flexible_joint_fmu(fresh_fmu_cache):
    from fmu_src.export.build import plant_fmu
    return plant_fmu("flexible_joint")


@pytest.fixture(scope="session")
def plant_fmus(fresh_fmu_cache):
    """A function (plant_id, fmi_version) -> FMU path; each FMU is built once per session."""
    from functools import cache
    from fmu_src.export.build import plant_fmu

    @cache
    def build(plant_id: str, fmi_version: int = 2):
        return plant_fmu(plant_id, fmi_version=fmi_version)
    return build


@pytest.fixture(scope="session")
def built_test_fmu(tmp_path_factory):
    """A function (model, fmi_version) -> FMU path of the hand-written test FMUs (tests/fmus:
    bouncing_ball, stair, typed_feedthrough, dahlquist_input); each is built once per session."""
    from functools import cache
    from fmus.build import build_test_fmu
    directory = tmp_path_factory.mktemp("test-fmus")

    @cache
    def build(model: str, fmi_version: int = 3):
        return build_test_fmu(model, fmi_version, directory)
    return build
