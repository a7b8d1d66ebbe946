from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.session_request_task import SessionRequestTask
from ..types import UNSET, Unset

T = TypeVar("T", bound="SessionRequest")


@_attrs_define
class SessionRequest:
    """What a live session is opened for.

    Attributes:
        task (SessionRequestTask):
        env (int | None | Unset): The scenario's environment (default 0).
        idle_s (int | None | Unset): Seconds without operator activity before the session ends (5–3600, default 120).
        object_ (None | str | Unset): The scenario's object: a built-in id or an upload's key (default: the task's seed
            object).
        pose (int | None | Unset): The scenario's pose (default 0).
    """

    task: SessionRequestTask
    env: int | None | Unset = UNSET
    idle_s: int | None | Unset = UNSET
    object_: None | str | Unset = UNSET
    pose: int | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        task = self.task.value

        env: int | None | Unset
        if isinstance(self.env, Unset):
            env = UNSET
        else:
            env = self.env

        idle_s: int | None | Unset
        if isinstance(self.idle_s, Unset):
            idle_s = UNSET
        else:
            idle_s = self.idle_s

        object_: None | str | Unset
        if isinstance(self.object_, Unset):
            object_ = UNSET
        else:
            object_ = self.object_

        pose: int | None | Unset
        if isinstance(self.pose, Unset):
            pose = UNSET
        else:
            pose = self.pose

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "task": task,
            }
        )
        if env is not UNSET:
            field_dict["env"] = env
        if idle_s is not UNSET:
            field_dict["idle_s"] = idle_s
        if object_ is not UNSET:
            field_dict["object"] = object_
        if pose is not UNSET:
            field_dict["pose"] = pose

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        task = SessionRequestTask(d.pop("task"))

        def _parse_env(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        env = _parse_env(d.pop("env", UNSET))

        def _parse_idle_s(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        idle_s = _parse_idle_s(d.pop("idle_s", UNSET))

        def _parse_object_(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        object_ = _parse_object_(d.pop("object", UNSET))

        def _parse_pose(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        pose = _parse_pose(d.pop("pose", UNSET))

        session_request = cls(
            task=task,
            env=env,
            idle_s=idle_s,
            object_=object_,
            pose=pose,
        )

        return session_request
