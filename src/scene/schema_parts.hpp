// The schema table's private vocabulary (src/scene/ only): the aliases and ranges its entries
// use, and the sections built outside schema.cpp (schema_runs.cpp: what a run records and how
// it is spread over ranks).
#pragma once
#include "binding.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem::schema_parts {

using binding::at;
using binding::listed;
using binding::wall;
using K = KeyType;
using U = KindUse;
using R = OnRestart;
using Sign = Range::Sign;
using Wall = WallEntry::Kind;

constexpr Range positive{.sign = Sign::positive};
constexpr Range non_negative{.sign = Sign::non_negative};
constexpr Range unit_interval{.lo = 0.0, .hi = 1.0, .lo_open = true};  // (0, 1]

SectionSpec averaging_section();
SectionSpec output_section();
SectionSpec parallel_section();

}  // namespace sbdem::schema_parts
