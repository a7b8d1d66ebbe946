from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.create_import_task import CreateImportTask
from ...models.error_body import ErrorBody
from ...models.import_accepted import ImportAccepted
from ...types import UNSET, File, Response, Unset


def _get_kwargs(
    *,
    body: File,
    as_: str | Unset = UNSET,
    episode: int | Unset = UNSET,
    task: CreateImportTask | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    params: dict[str, Any] = {}

    params["as"] = as_

    params["episode"] = episode

    json_task: str | Unset = UNSET
    if not isinstance(task, Unset):
        json_task = task.value

    params["task"] = json_task

    params["object"] = object_

    params["env"] = env

    params["pose"] = pose

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/api/v1/imports",
        "params": params,
    }

    _kwargs["content"] = body.payload
    headers["Content-Type"] = "application/octet-stream"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | ImportAccepted | None:
    if response.status_code == 202:
        response_202 = ImportAccepted.from_dict(response.json())

        return response_202

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = ErrorBody.from_dict(response.json())

        return response_401

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 413:
        response_413 = ErrorBody.from_dict(response.json())

        return response_413

    if response.status_code == 422:
        response_422 = ErrorBody.from_dict(response.json())

        return response_422

    if response.status_code == 429:
        response_429 = ErrorBody.from_dict(response.json())

        return response_429

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[ErrorBody | ImportAccepted]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: File,
    as_: str | Unset = UNSET,
    episode: int | Unset = UNSET,
    task: CreateImportTask | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
) -> Response[ErrorBody | ImportAccepted]:
    """Import a dataset or one episode as a seed: the body is a robomimic HDF5 file or a tar of a
    LeRobot v3.0 dataset folder (raw, or the first file field of a multipart form). Its headers are
    checked against the task's layout at once; the `import` job then reads the data.

    Args:
        as_ (str | Unset):
        episode (int | Unset):
        task (CreateImportTask | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        body (File):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | ImportAccepted]
    """

    kwargs = _get_kwargs(
        body=body,
        as_=as_,
        episode=episode,
        task=task,
        object_=object_,
        env=env,
        pose=pose,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient,
    body: File,
    as_: str | Unset = UNSET,
    episode: int | Unset = UNSET,
    task: CreateImportTask | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
) -> ErrorBody | ImportAccepted | None:
    """Import a dataset or one episode as a seed: the body is a robomimic HDF5 file or a tar of a
    LeRobot v3.0 dataset folder (raw, or the first file field of a multipart form). Its headers are
    checked against the task's layout at once; the `import` job then reads the data.

    Args:
        as_ (str | Unset):
        episode (int | Unset):
        task (CreateImportTask | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        body (File):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | ImportAccepted
    """

    return sync_detailed(
        client=client,
        body=body,
        as_=as_,
        episode=episode,
        task=task,
        object_=object_,
        env=env,
        pose=pose,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: File,
    as_: str | Unset = UNSET,
    episode: int | Unset = UNSET,
    task: CreateImportTask | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
) -> Response[ErrorBody | ImportAccepted]:
    """Import a dataset or one episode as a seed: the body is a robomimic HDF5 file or a tar of a
    LeRobot v3.0 dataset folder (raw, or the first file field of a multipart form). Its headers are
    checked against the task's layout at once; the `import` job then reads the data.

    Args:
        as_ (str | Unset):
        episode (int | Unset):
        task (CreateImportTask | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        body (File):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | ImportAccepted]
    """

    kwargs = _get_kwargs(
        body=body,
        as_=as_,
        episode=episode,
        task=task,
        object_=object_,
        env=env,
        pose=pose,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient,
    body: File,
    as_: str | Unset = UNSET,
    episode: int | Unset = UNSET,
    task: CreateImportTask | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
) -> ErrorBody | ImportAccepted | None:
    """Import a dataset or one episode as a seed: the body is a robomimic HDF5 file or a tar of a
    LeRobot v3.0 dataset folder (raw, or the first file field of a multipart form). Its headers are
    checked against the task's layout at once; the `import` job then reads the data.

    Args:
        as_ (str | Unset):
        episode (int | Unset):
        task (CreateImportTask | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        body (File):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | ImportAccepted
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
            as_=as_,
            episode=episode,
            task=task,
            object_=object_,
            env=env,
            pose=pose,
        )
    ).parsed
