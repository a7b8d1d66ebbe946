from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.replay_object_source_type_0 import ReplayObjectSourceType0
    from ..models.replay_shapes_item import ReplayShapesItem
    from ..models.table import Table


T = TypeVar("T", bound="Replay")


@_attrs_define
class Replay:
    """A trajectory in the form the dashboard's viewer draws.

    Attributes:
        cameras (list[str]): The cameras `/trajectories/{id}/frame` (or the seed's) renders for this task, the
            default first.
        fps (float): Samples per second of episode time (control rate / stride).
        frames (list[str]): Names of the moving frames (robot links, then objects), in the order of `poses`.
        object_id (str):
        poses (list[list[list[float]]]): Per sample, per frame: `[x, y, z, qx, qy, qz, qw]` (world frame); empty when
            the file
            recorded no frames.
        robot (str):
        shapes (list[ReplayShapesItem]): Geometry attached to frames (or to `world`): the table, links, objects.
        source (str):
        steps (int): Control steps in the file.
        stride (int): Steps between two samples.
        success (bool): The trajectory's own success flag (from its metadata).
        success_flags (list[bool]): Per sample: the step's success flag.
        t (list[float]): Episode time of each sample, seconds.
        task (str):
        object_source (None | ReplayObjectSourceType0 | Unset): An uploaded object's upload id, preparation version and
            mesh SHA-256 (absent for the
            catalog's own objects).
        success_sample (int | None | Unset): First sample at which the task counted as solved.
        table (None | Table | Unset):
    """

    cameras: list[str]
    fps: float
    frames: list[str]
    object_id: str
    poses: list[list[list[float]]]
    robot: str
    shapes: list[ReplayShapesItem]
    source: str
    steps: int
    stride: int
    success: bool
    success_flags: list[bool]
    t: list[float]
    task: str
    object_source: None | ReplayObjectSourceType0 | Unset = UNSET
    success_sample: int | None | Unset = UNSET
    table: None | Table | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.replay_object_source_type_0 import ReplayObjectSourceType0
        from ..models.table import Table

        cameras = self.cameras

        fps = self.fps

        frames = self.frames

        object_id = self.object_id

        poses = []
        for poses_item_data in self.poses:
            poses_item = []
            for poses_item_item_data in poses_item_data:
                poses_item_item = poses_item_item_data

                poses_item.append(poses_item_item)

            poses.append(poses_item)

        robot = self.robot

        shapes = []
        for shapes_item_data in self.shapes:
            shapes_item = shapes_item_data.to_dict()
            shapes.append(shapes_item)

        source = self.source

        steps = self.steps

        stride = self.stride

        success = self.success

        success_flags = self.success_flags

        t = self.t

        task = self.task

        object_source: dict[str, Any] | None | Unset
        if isinstance(self.object_source, Unset):
            object_source = UNSET
        elif isinstance(self.object_source, ReplayObjectSourceType0):
            object_source = self.object_source.to_dict()
        else:
            object_source = self.object_source

        success_sample: int | None | Unset
        if isinstance(self.success_sample, Unset):
            success_sample = UNSET
        else:
            success_sample = self.success_sample

        table: dict[str, Any] | None | Unset
        if isinstance(self.table, Unset):
            table = UNSET
        elif isinstance(self.table, Table):
            table = self.table.to_dict()
        else:
            table = self.table

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "cameras": cameras,
                "fps": fps,
                "frames": frames,
                "object_id": object_id,
                "poses": poses,
                "robot": robot,
                "shapes": shapes,
                "source": source,
                "steps": steps,
                "stride": stride,
                "success": success,
                "success_flags": success_flags,
                "t": t,
                "task": task,
            }
        )
        if object_source is not UNSET:
            field_dict["object_source"] = object_source
        if success_sample is not UNSET:
            field_dict["success_sample"] = success_sample
        if table is not UNSET:
            field_dict["table"] = table

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.replay_object_source_type_0 import ReplayObjectSourceType0
        from ..models.replay_shapes_item import ReplayShapesItem
        from ..models.table import Table

        d = dict(src_dict)
        cameras = cast(list[str], d.pop("cameras"))

        fps = d.pop("fps")

        frames = cast(list[str], d.pop("frames"))

        object_id = d.pop("object_id")

        poses = []
        _poses = d.pop("poses")
        for poses_item_data in _poses:
            poses_item = []
            _poses_item = poses_item_data
            for poses_item_item_data in _poses_item:
                poses_item_item = cast(list[float], poses_item_item_data)

                poses_item.append(poses_item_item)

            poses.append(poses_item)

        robot = d.pop("robot")

        shapes = []
        _shapes = d.pop("shapes")
        for shapes_item_data in _shapes:
            shapes_item = ReplayShapesItem.from_dict(shapes_item_data)

            shapes.append(shapes_item)

        source = d.pop("source")

        steps = d.pop("steps")

        stride = d.pop("stride")

        success = d.pop("success")

        success_flags = cast(list[bool], d.pop("success_flags"))

        t = cast(list[float], d.pop("t"))

        task = d.pop("task")

        def _parse_object_source(
            data: object,
        ) -> None | ReplayObjectSourceType0 | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                object_source_type_0 = ReplayObjectSourceType0.from_dict(data)

                return object_source_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ReplayObjectSourceType0 | Unset, data)

        object_source = _parse_object_source(d.pop("object_source", UNSET))

        def _parse_success_sample(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        success_sample = _parse_success_sample(d.pop("success_sample", UNSET))

        def _parse_table(data: object) -> None | Table | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                table_type_0 = Table.from_dict(data)

                return table_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Table | Unset, data)

        table = _parse_table(d.pop("table", UNSET))

        replay = cls(
            cameras=cameras,
            fps=fps,
            frames=frames,
            object_id=object_id,
            poses=poses,
            robot=robot,
            shapes=shapes,
            source=source,
            steps=steps,
            stride=stride,
            success=success,
            success_flags=success_flags,
            t=t,
            task=task,
            object_source=object_source,
            success_sample=success_sample,
            table=table,
        )

        replay.additional_properties = d
        return replay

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
