// doctest entry point for the core test suite (needs nothing outside the repository).
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>
