#include "terrain/grid_node/wire_conversions.h"

namespace terrain {
namespace grid_node {
namespace {

void FillHeader(int64_t stamp_ns, uint64_t sequence, msg::common::Header* h) {
  h->stamp_ns(stamp_ns);
  h->frame_id("map");
  h->sequence_number(sequence);
}

}  // namespace

void ToMessage(const TileData& d, int64_t stamp_ns, uint64_t sequence, msg::grid::GridTile* m) {
  FillHeader(stamp_ns, sequence, &m->header());
  m->key().x(d.key_x);
  m->key().y(d.key_y);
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

TileData FromMessage(const msg::grid::GridTile& m) {
  TileData d;
  d.key_x = m.key().x();
  d.key_y = m.key().y();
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

void ToMessage(const ColumnsData& d, int64_t stamp_ns, uint64_t sequence, msg::blocks::VoxelColumns* m) {
  FillHeader(stamp_ns, sequence, &m->header());
  m->region().x(d.region_x);
  m->region().y(d.region_y);
  m->region().z(d.region_z);
  m->map_version(d.map_version);
  m->resolution(d.resolution);
  m->origin_key_x(d.origin_key_x);
  m->origin_key_y(d.origin_key_y);
  m->size_x(d.size_x);
  m->size_y(d.size_y);
  m->column_start(d.column_start);
  m->z_index(d.z_index);
  m->labels(d.labels);
  m->elevations(d.elevations);
  m->ground_plane().normal().x(d.normal[0]);
  m->ground_plane().normal().y(d.normal[1]);
  m->ground_plane().normal().z(d.normal[2]);
  m->ground_plane().offset(d.offset);
}

ColumnsData FromMessage(const msg::blocks::VoxelColumns& m) {
  ColumnsData d;
  d.stamp_ns = m.header().stamp_ns();
  d.region_x = m.region().x();
  d.region_y = m.region().y();
  d.region_z = m.region().z();
  d.map_version = m.map_version();
  d.resolution = m.resolution();
  d.origin_key_x = m.origin_key_x();
  d.origin_key_y = m.origin_key_y();
  d.size_x = m.size_x();
  d.size_y = m.size_y();
  d.column_start = m.column_start();
  d.z_index = m.z_index();
  d.labels = m.labels();
  d.elevations = m.elevations();
  d.normal[0] = m.ground_plane().normal().x();
  d.normal[1] = m.ground_plane().normal().y();
  d.normal[2] = m.ground_plane().normal().z();
  d.offset = m.ground_plane().offset();
  return d;
}

void ToMessage(const QueryData& d, msg::grid::GridQueryRequest* m) {
  m->request_id(d.request_id);
  m->client_id(d.client_id);
  m->level(d.level == Level::kCoarse ? msg::grid::COARSE : msg::grid::FINE);
  m->min_x(d.min_x);
  m->min_y(d.min_y);
  m->max_x(d.max_x);
  m->max_y(d.max_y);
}

QueryData FromMessage(const msg::grid::GridQueryRequest& m) {
  QueryData d;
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

void ToMessage(const ReplyData& d, int64_t stamp_ns, uint64_t sequence, msg::grid::GridQueryReply* m) {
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

ReplyData FromMessage(const msg::grid::GridQueryReply& m) {
  ReplyData d;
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
