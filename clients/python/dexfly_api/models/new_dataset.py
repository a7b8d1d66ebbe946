from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="NewDataset")


@_attrs_define
class NewDataset:
    """What a producer writes of a dataset (the row less its id, job and time).

    Attributes:
        attempts (int): Generation attempts and successes of the producing run.
        config_hash (str):
        configs (int):
        envs (int):
        objects (int): Distinct objects (O), environments (E), poses (P) and (o, e, p) configurations.
        poses (int):
        source (str): augmented, rollout, …
        successes (int):
        task (str):
    """

    attempts: int
    config_hash: str
    configs: int
    envs: int
    objects: int
    poses: int
    source: str
    successes: int
    task: str
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        attempts = self.attempts

        config_hash = self.config_hash

        configs = self.configs

        envs = self.envs

        objects = self.objects

        poses = self.poses

        source = self.source

        successes = self.successes

        task = self.task

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "attempts": attempts,
                "config_hash": config_hash,
                "configs": configs,
                "envs": envs,
                "objects": objects,
                "poses": poses,
                "source": source,
                "successes": successes,
                "task": task,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        attempts = d.pop("attempts")

        config_hash = d.pop("config_hash")

        configs = d.pop("configs")

        envs = d.pop("envs")

        objects = d.pop("objects")

        poses = d.pop("poses")

        source = d.pop("source")

        successes = d.pop("successes")

        task = d.pop("task")

        new_dataset = cls(
            attempts=attempts,
            config_hash=config_hash,
            configs=configs,
            envs=envs,
            objects=objects,
            poses=poses,
            source=source,
            successes=successes,
            task=task,
        )

        new_dataset.additional_properties = d
        return new_dataset

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> Any:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
