from http import HTTPStatus
from typing import Any
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.error_body import ErrorBody
from ...models.failure_page import FailurePage
from ...types import UNSET, Response, Unset


def _get_kwargs(
    id: int,
    *,
    stage: str | Unset = UNSET,
    object_: str | Unset = UNSET,
    kind: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    limit: int | Unset = 100,
    offset: int | Unset = UNSET,
) -> dict[str, Any]:

    params: dict[str, Any] = {}

    params["stage"] = stage

    params["object"] = object_

    params["kind"] = kind

    params["env"] = env

    params["pose"] = pose

    params["limit"] = limit

    params["offset"] = offset

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/api/v1/jobs/{id}/failures".format(
            id=quote(str(id), safe=""),
        ),
        "params": params,
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | FailurePage | None:
    if response.status_code == 200:
        response_200 = FailurePage.from_dict(response.json())

        return response_200

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 404:
        response_404 = ErrorBody.from_dict(response.json())

        return response_404

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[ErrorBody | FailurePage]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    stage: str | Unset = UNSET,
    object_: str | Unset = UNSET,
    kind: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    limit: int | Unset = 100,
    offset: int | Unset = UNSET,
) -> Response[ErrorBody | FailurePage]:
    """The failed A_EP attempts and rollouts of a job, with the success test's reason in words and
    its condition (`kind`), scenario and seed; filtered, a page at a time, with the counts of all
    of them per object and per scenario.

    Args:
        id (int):
        stage (str | Unset):
        object_ (str | Unset):
        kind (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        limit (int | Unset):  Default: 100.
        offset (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | FailurePage]
    """

    kwargs = _get_kwargs(
        id=id,
        stage=stage,
        object_=object_,
        kind=kind,
        env=env,
        pose=pose,
        limit=limit,
        offset=offset,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    stage: str | Unset = UNSET,
    object_: str | Unset = UNSET,
    kind: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    limit: int | Unset = 100,
    offset: int | Unset = UNSET,
) -> ErrorBody | FailurePage | None:
    """The failed A_EP attempts and rollouts of a job, with the success test's reason in words and
    its condition (`kind`), scenario and seed; filtered, a page at a time, with the counts of all
    of them per object and per scenario.

    Args:
        id (int):
        stage (str | Unset):
        object_ (str | Unset):
        kind (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        limit (int | Unset):  Default: 100.
        offset (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | FailurePage
    """

    return sync_detailed(
        id=id,
        client=client,
        stage=stage,
        object_=object_,
        kind=kind,
        env=env,
        pose=pose,
        limit=limit,
        offset=offset,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    stage: str | Unset = UNSET,
    object_: str | Unset = UNSET,
    kind: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    limit: int | Unset = 100,
    offset: int | Unset = UNSET,
) -> Response[ErrorBody | FailurePage]:
    """The failed A_EP attempts and rollouts of a job, with the success test's reason in words and
    its condition (`kind`), scenario and seed; filtered, a page at a time, with the counts of all
    of them per object and per scenario.

    Args:
        id (int):
        stage (str | Unset):
        object_ (str | Unset):
        kind (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        limit (int | Unset):  Default: 100.
        offset (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | FailurePage]
    """

    kwargs = _get_kwargs(
        id=id,
        stage=stage,
        object_=object_,
        kind=kind,
        env=env,
        pose=pose,
        limit=limit,
        offset=offset,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    stage: str | Unset = UNSET,
    object_: str | Unset = UNSET,
    kind: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    limit: int | Unset = 100,
    offset: int | Unset = UNSET,
) -> ErrorBody | FailurePage | None:
    """The failed A_EP attempts and rollouts of a job, with the success test's reason in words and
    its condition (`kind`), scenario and seed; filtered, a page at a time, with the counts of all
    of them per object and per scenario.

    Args:
        id (int):
        stage (str | Unset):
        object_ (str | Unset):
        kind (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        limit (int | Unset):  Default: 100.
        offset (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | FailurePage
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
            stage=stage,
            object_=object_,
            kind=kind,
            env=env,
            pose=pose,
            limit=limit,
            offset=offset,
        )
    ).parsed
