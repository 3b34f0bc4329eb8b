#include "terrain/grid_node/conversions.h"

namespace terrain {
namespace grid_node {
namespace {

using grid_server::GridQuery;
using grid_server::GridReply;
using grid_server::Level;
using grid_server::QueryStatus;

void FillHeader(int64_t stamp_ns, uint64_t sequence, msg::common::Header* h) {
  map_types::FillHeader(stamp_ns, sequence, "map", h);
}

}  // namespace

void ToMessage(const grid::TileRaster& d, int64_t stamp_ns, uint64_t sequence, msg::grid::GridTile* m) {
  FillHeader(stamp_ns, sequence, &m->header());
  m->key().x(d.key.x);
  m->key().y(d.key.y);
  m->version(d.version);
  m->resolution(d.resolution);
  m->origin_x(d.origin_x);
  m->origin_y(d.origin_y);
  m->size_x(d.size_x);
  m->size_y(d.size_y);
  m->heights(d.heights);
  m->labels(d.labels);
  m->catalogue(d.catalogue);
}

grid::TileRaster FromMessage(const msg::grid::GridTile& m) {
  grid::TileRaster d;
  d.key.x = m.key().x();
  d.key.y = m.key().y();
  d.version = m.version();
  d.resolution = m.resolution();
  d.origin_x = m.origin_x();
  d.origin_y = m.origin_y();
  d.size_x = m.size_x();
  d.size_y = m.size_y();
  d.heights = m.heights();
  d.labels = m.labels();
  d.catalogue = m.catalogue();
  return d;
}

void ToMessage(const GridQuery& d, msg::grid::GridQueryRequest* m) {
  m->request_id(d.request_id);
  m->client_id(d.client_id);
  m->level(d.level == Level::kCoarse ? msg::grid::COARSE : msg::grid::FINE);
  m->min_x(d.min_x);
  m->min_y(d.min_y);
  m->max_x(d.max_x);
  m->max_y(d.max_y);
}

GridQuery FromMessage(const msg::grid::GridQueryRequest& m) {
  GridQuery d;
  d.request_id = m.request_id();
  d.client_id = m.client_id();
  d.level_valid = m.level() == msg::grid::FINE || m.level() == msg::grid::COARSE;
  d.level = m.level() == msg::grid::COARSE ? Level::kCoarse : Level::kFine;
  d.min_x = m.min_x();
  d.min_y = m.min_y();
  d.max_x = m.max_x();
  d.max_y = m.max_y();
  return d;
}

void ToMessage(const GridReply& d, int64_t stamp_ns, uint64_t sequence, msg::grid::GridQueryReply* m) {
  FillHeader(stamp_ns, sequence, &m->header());
  m->request_id(d.request_id);
  m->client_id(d.client_id);
  switch (d.status) {
    case QueryStatus::kOk: m->status(msg::grid::QUERY_OK); break;
    case QueryStatus::kEmpty: m->status(msg::grid::QUERY_EMPTY); break;
    case QueryStatus::kInvalid: m->status(msg::grid::QUERY_INVALID); break;
  }
  m->message(d.message);
  m->level(d.level == Level::kCoarse ? msg::grid::COARSE : msg::grid::FINE);
  m->resolution(d.resolution);
  m->origin_x(d.origin_x);
  m->origin_y(d.origin_y);
  m->size_x(d.size_x);
  m->size_y(d.size_y);
  m->heights(d.heights);
  m->labels(d.labels);
  m->class_count(d.class_count);
  m->class_probabilities(d.class_probabilities);
}

GridReply FromMessage(const msg::grid::GridQueryReply& m) {
  GridReply d;
  d.request_id = m.request_id();
  d.client_id = m.client_id();
  d.status = m.status() == msg::grid::QUERY_OK      ? QueryStatus::kOk
             : m.status() == msg::grid::QUERY_EMPTY ? QueryStatus::kEmpty
                                               : QueryStatus::kInvalid;
  d.message = m.message();
  d.level = m.level() == msg::grid::COARSE ? Level::kCoarse : Level::kFine;
  d.resolution = m.resolution();
  d.origin_x = m.origin_x();
  d.origin_y = m.origin_y();
  d.size_x = m.size_x();
  d.size_y = m.size_y();
  d.heights = m.heights();
  d.labels = m.labels();
  d.class_count = m.class_count();
  d.class_probabilities = m.class_probabilities();
  return d;
}

}  // namespace grid_node
}  // namespace terrain
