"""Attributes computed on first use: :func:`functools.cached_property` without its lock.

Python 3.11's ``cached_property`` takes a re-entrant lock on every first access (~1 µs); the
planner's curves and blend profiles make a few hundred first accesses per plan, each from one
thread. :class:`lazy` computes the value and stores it in the instance's ``__dict__`` (which
then shadows the descriptor, as with ``cached_property``, frozen dataclasses included)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar, overload

T = TypeVar("T")


class lazy(Generic[T]):  # (lower case: used as a decorator, like cached_property)
    """``@lazy`` on a method: its value, computed once per instance on first access."""

    def __init__(self, func: Callable[[Any], T]) -> None:
        self.func = func
        self.name = func.__name__
        self.__doc__ = func.__doc__

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, instance: None, owner: type | None = None) -> lazy[T]: ...

    @overload
    def __get__(self, instance: object, owner: type | None = None) -> T: ...

    def __get__(self, instance: object | None, owner: type | None = None) -> T | lazy[T]:
        if instance is None:
            return self
        value = instance.__dict__[self.name] = self.func(instance)
        return value


__all__ = ["lazy"]
