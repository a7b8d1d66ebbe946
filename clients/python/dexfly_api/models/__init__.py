"""Contains all the data models used in inputs/outputs"""

from .ablation import Ablation
from .aep_objects import AepObjects
from .augment_overrides import AugmentOverrides
from .baseline_kind import BaselineKind
from .baseline_overrides import BaselineOverrides
from .callback import Callback
from .catalog_object import CatalogObject
from .code import Code
from .create_import_task import CreateImportTask
from .dataset import Dataset
from .dataset_archive_format import DatasetArchiveFormat
from .dataset_contact_sheet_camera import DatasetContactSheetCamera
from .dataset_deleted import DatasetDeleted
from .dataset_operation_type_0 import DatasetOperationType0
from .dataset_summary import DatasetSummary
from .derive_op import DeriveOp
from .derive_request import DeriveRequest
from .environment import Environment
from .environment_look import EnvironmentLook
from .error_body import ErrorBody
from .evaluate_overrides import EvaluateOverrides
from .export_format import ExportFormat
from .export_overrides import ExportOverrides
from .failure import Failure
from .failure_count import FailureCount
from .failure_frame_camera import FailureFrameCamera
from .failure_page import FailurePage
from .failure_replay import FailureReplay
from .flywheel_overrides import FlywheelOverrides
from .import_accepted import ImportAccepted
from .job import Job
from .job_event import JobEvent
from .job_event_data import JobEventData
from .job_events_response_200 import JobEventsResponse200
from .job_kind import JobKind
from .job_payload import JobPayload
from .job_report_response_200 import JobReportResponse200
from .job_request import JobRequest
from .job_request_preset_type_1 import JobRequestPresetType1
from .job_request_preset_type_2_type_1 import JobRequestPresetType2Type1
from .job_request_preset_type_3_type_1 import JobRequestPresetType3Type1
from .job_request_task import JobRequestTask
from .job_result_type_0 import JobResultType0
from .job_status import JobStatus
from .lineage import Lineage
from .list_jobs_status import ListJobsStatus
from .mesh_form import MeshForm
from .new_callback import NewCallback
from .new_dataset import NewDataset
from .new_object import NewObject
from .new_seed import NewSeed
from .new_trajectory import NewTrajectory
from .object_accepted import ObjectAccepted
from .parent_ref import ParentRef
from .queued_job import QueuedJob
from .recording_form import RecordingForm
from .replay import Replay
from .replay_object_source_type_0 import ReplayObjectSourceType0
from .replay_shapes_item import ReplayShapesItem
from .scenario_row import ScenarioRow
from .seed import Seed
from .seed_frame_camera import SeedFrameCamera
from .selection import Selection
from .session import Session
from .session_request import SessionRequest
from .session_request_task import SessionRequestTask
from .source_select import SourceSelect
from .stage import Stage
from .table import Table
from .trajectory_frame_camera import TrajectoryFrameCamera
from .trajectory_record import TrajectoryRecord
from .upload_form import UploadForm
from .upload_hand_tracking_format import UploadHandTrackingFormat
from .upload_hand_tracking_task import UploadHandTrackingTask
from .upload_object_format import UploadObjectFormat
from .upload_seed_task import UploadSeedTask
from .user_object import UserObject

__all__ = (
    "Ablation",
    "AepObjects",
    "AugmentOverrides",
    "BaselineKind",
    "BaselineOverrides",
    "Callback",
    "CatalogObject",
    "Code",
    "CreateImportTask",
    "Dataset",
    "DatasetArchiveFormat",
    "DatasetContactSheetCamera",
    "DatasetDeleted",
    "DatasetOperationType0",
    "DatasetSummary",
    "DeriveOp",
    "DeriveRequest",
    "Environment",
    "EnvironmentLook",
    "ErrorBody",
    "EvaluateOverrides",
    "ExportFormat",
    "ExportOverrides",
    "Failure",
    "FailureCount",
    "FailureFrameCamera",
    "FailurePage",
    "FailureReplay",
    "FlywheelOverrides",
    "ImportAccepted",
    "Job",
    "JobEvent",
    "JobEventData",
    "JobEventsResponse200",
    "JobKind",
    "JobPayload",
    "JobReportResponse200",
    "JobRequest",
    "JobRequestPresetType1",
    "JobRequestPresetType2Type1",
    "JobRequestPresetType3Type1",
    "JobRequestTask",
    "JobResultType0",
    "JobStatus",
    "Lineage",
    "ListJobsStatus",
    "MeshForm",
    "NewCallback",
    "NewDataset",
    "NewObject",
    "NewSeed",
    "NewTrajectory",
    "ObjectAccepted",
    "ParentRef",
    "QueuedJob",
    "RecordingForm",
    "Replay",
    "ReplayObjectSourceType0",
    "ReplayShapesItem",
    "ScenarioRow",
    "Seed",
    "SeedFrameCamera",
    "Selection",
    "Session",
    "SessionRequest",
    "SessionRequestTask",
    "SourceSelect",
    "Stage",
    "Table",
    "TrajectoryFrameCamera",
    "TrajectoryRecord",
    "UploadForm",
    "UploadHandTrackingFormat",
    "UploadHandTrackingTask",
    "UploadObjectFormat",
    "UploadSeedTask",
    "UserObject",
)
