// An Eclipse Cyclone DDS 0.10 participant on our topics, with the types Cyclone's idlc generates
// from idl/ unchanged: the other vendor of tests/interop/cyclone_interop_test.cpp.
//
// terrain-cyclone-peer read --domain N [--seconds S]
//
// Reads terrain/heartbeat, terrain/camera_pose, terrain/grid_tiles and terrain/frames and prints
// one line per sample ("heartbeat instance_id=... service=...", a frame with the sums of its
// depth and colour values; "grid_tile_gone key=X,Y instance_state=S" for a tile unregistered or
// disposed), and "MATCHED <topic> <n>" when the number of our writers it matches changes. Ends
// at EOF on stdin or after S seconds (default 50).
//
// terrain-cyclone-peer write-plan --domain N --id ID [--id ID ...] [--seconds S] [--xcdr2]
//                                 [--route SX,SY,GX,GY]
//
// Writes one PlanRequest per ID on terrain/plan_request (reliable, transient-local, keep-last 1
// per key: our map_state profile) once a reader matched, prints "WROTE <id>", then keeps the
// writer alive until EOF on stdin or S seconds, printing the PlanResults on terrain/plan_result
// ("plan_result request_id=... status=...") and the services' heartbeats ("service_heartbeat
// service=..."). --xcdr2: the writer offers XCDR2 only, which Fast DDS 2.9 cannot decode;
// "INCOMPATIBLE_QOS <topic> policy=<name> count=<n>" when Cyclone refuses a reader of ours.
//
// Prints "READY" once its entities exist. Exit code 0, or 1 on a setup error (printed).
// QoS is given explicitly to match deploy/dds/profiles.xml; the data representation is
// Cyclone's default (XCDR1 for these @final types, what Fast DDS 2.9 reads and writes).
#include <inttypes.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dds/dds.h"
#include "terrain_grid.h"
#include "terrain_sensor.h"
#include "terrain_plan.h"
#include "terrain_slam.h"
#include "terrain_system.h"

static int Fail(const char* what, dds_return_t rc) {
  printf("ERROR %s: %s\n", what, dds_strretcode(rc));
  fflush(stdout);
  return 1;
}

/* True when stdin reached EOF (the test's "stop"); waits up to timeout_ms for it. */
static bool StdinClosed(int timeout_ms) {
  struct pollfd p = {.fd = 0, .events = POLLIN};
  if (poll(&p, 1, timeout_ms) <= 0) return false;
  char buf[256];
  return read(0, buf, sizeof buf) <= 0;
}

static dds_qos_t* StateQos(void) { /* map_state / pose_stream: reliable, transient-local */
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  return qos;
}

static dds_qos_t* StatusQos(void) { /* status: best-effort, volatile, keep-last 1 */
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  return qos;
}

static dds_entity_t Reader(dds_entity_t participant, const dds_topic_descriptor_t* desc,
                           const char* name, dds_qos_t* qos) {
  dds_entity_t topic = dds_create_topic(participant, desc, name, NULL, NULL);
  if (topic < 0) {
    dds_delete_qos(qos);
    return topic;
  }
  dds_entity_t reader = dds_create_reader(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  return reader;
}

static void PrintMatched(dds_entity_t reader, const char* name, uint32_t* last) {
  dds_subscription_matched_status_t st;
  if (dds_get_subscription_matched_status(reader, &st) == DDS_RETCODE_OK &&
      st.current_count != *last) {
    *last = st.current_count;
    printf("MATCHED %s %" PRIu32 "\n", name, st.current_count);
  }
}

static void PrintHeader(const terrain_msg_common_Header* h) {
  printf(" stamp_ns=%" PRId64 " frame_id=%s seq=%" PRIu64, h->stamp_ns, h->frame_id,
         h->sequence_number);
}

static int Read(dds_entity_t participant, int seconds) {
  dds_entity_t hb =
      Reader(participant, &terrain_msg_system_Heartbeat_desc, "terrain/heartbeat", StatusQos());
  dds_entity_t pose =
      Reader(participant, &terrain_msg_slam_CameraPose_desc, "terrain/camera_pose", StateQos());
  dds_entity_t tiles =
      Reader(participant, &terrain_msg_grid_GridTile_desc, "terrain/grid_tiles", StateQos());
  if (hb < 0) return Fail("heartbeat reader", hb);
  if (pose < 0) return Fail("camera_pose reader", pose);
  dds_entity_t frames =
      Reader(participant, &terrain_msg_sensor_RgbdFrame_desc, "terrain/frames", StatusQos());
  if (tiles < 0) return Fail("grid_tiles reader", tiles);
  if (frames < 0) return Fail("frames reader", frames);
  printf("READY\n");
  fflush(stdout);
  uint32_t matched[4] = {0, 0, 0, 0};
  for (int tick = 0; tick < seconds * 100; ++tick) {
    PrintMatched(hb, "terrain/heartbeat", &matched[0]);
    PrintMatched(pose, "terrain/camera_pose", &matched[1]);
    PrintMatched(tiles, "terrain/grid_tiles", &matched[2]);
    PrintMatched(frames, "terrain/frames", &matched[3]);
    void* samples[1] = {NULL};
    dds_sample_info_t info;
    while (dds_take(hb, samples, &info, 1, 1) > 0) {
      const terrain_msg_system_Heartbeat* s = samples[0];
      if (info.valid_data) {
        printf("heartbeat instance_id=%" PRIu64 " service=%s host=%s pid=%" PRIu32
               " state=%d rate_hz=%.3f"
               " queue_depth=%" PRIu32 " last_error=%s uptime_s=%.3f counters=%" PRIu32,
               s->instance_id, s->service, s->host, s->pid, (int)s->state, s->rate_hz,
               s->queue_depth, s->last_error, s->uptime_s, s->counters._length);
        for (uint32_t i = 0; i < s->counters._length; ++i) {
          printf(" %s:%" PRIu64, s->counters._buffer[i].name, s->counters._buffer[i].value);
        }
        PrintHeader(&s->header);
        printf("\n");
      }
      dds_return_loan(hb, samples, 1);
      samples[0] = NULL;
    }
    while (dds_take(pose, samples, &info, 1, 1) > 0) {
      const terrain_msg_slam_CameraPose* s = samples[0];
      if (info.valid_data) {
        const struct terrain_msg_common_Pose3* p = &s->camera_to_map;
        printf("camera_pose frame_index=%" PRIu64
               " state=%d position=%.3f,%.3f,%.3f orientation=%.3f,%.3f,%.3f,%.3f"
               " source=%s",
               s->frame_index, (int)s->state, p->position.x, p->position.y, p->position.z,
               p->orientation.x, p->orientation.y, p->orientation.z, p->orientation.w, s->source);
        PrintHeader(&s->header);
        printf("\n");
      }
      dds_return_loan(pose, samples, 1);
      samples[0] = NULL;
    }
    while (dds_take(tiles, samples, &info, 1, 1) > 0) {
      const terrain_msg_grid_GridTile* s = samples[0];
      if (info.valid_data) {
        double height_sum = 0;
        for (uint32_t i = 0; i < s->heights._length; ++i) height_sum += s->heights._buffer[i];
        uint64_t label_sum = 0;
        for (uint32_t i = 0; i < s->labels._length; ++i) label_sum += s->labels._buffer[i];
        printf("grid_tile key=%" PRId32 ",%" PRId32 " version=%" PRIu64
               " resolution=%.4f origin=%.3f,%.3f"
               " size=%" PRIu32 "x%" PRIu32 " heights=%" PRIu32 " height_sum=%.3f labels=%" PRIu32
               " label_sum=%" PRIu64 " catalogue=%s",
               s->key.x, s->key.y, s->version, s->resolution, s->origin_x, s->origin_y, s->size_x,
               s->size_y, s->heights._length, height_sum, s->labels._length, label_sum,
               s->catalogue);
        PrintHeader(&s->header);
        printf("\n");
      } else {
        /* An unregistration or disposal: the key fields came from our key hash / key payload. */
        printf("grid_tile_gone key=%" PRId32 ",%" PRId32 " instance_state=%d\n", s->key.x, s->key.y,
               (int)info.instance_state);
      }
      dds_return_loan(tiles, samples, 1);
      samples[0] = NULL;
    }
    while (dds_take(frames, samples, &info, 1, 1) > 0) {
      const terrain_msg_sensor_RgbdFrame* s = samples[0];
      if (info.valid_data) {
        uint64_t depth_sum = 0;
        for (uint32_t i = 0; i < s->depth._length; ++i) depth_sum += s->depth._buffer[i];
        uint64_t rgb_sum = 0;
        for (uint32_t i = 0; i < s->rgb._length; ++i) rgb_sum += s->rgb._buffer[i];
        printf("frame frame_index=%" PRIu64 " size=%" PRIu32 "x%" PRIu32 " fx=%.2f depth=%" PRIu32
               " depth_sum=%" PRIu64 " rgb=%" PRIu32 " rgb_sum=%" PRIu64 " source=%s",
               s->frame_index, s->intrinsics.width, s->intrinsics.height, s->intrinsics.fx,
               s->depth._length, depth_sum, s->rgb._length, rgb_sum, s->source);
        PrintHeader(&s->header);
        printf("\n");
      }
      dds_return_loan(frames, samples, 1);
      samples[0] = NULL;
    }
    fflush(stdout);
    if (StdinClosed(10)) break;
  }
  return 0;
}

// A digest of every number of a PlanResult's path, in a fixed order (the test computes the same
// from the sample its own Subscriber got): equal digests mean equal arrays, nested sequences,
// booleans and octets across the two vendors' (de)serialisers.
static double PlanDigest(const terrain_msg_plan_PlanResult* r) {
  double d = 0;
  for (uint32_t i = 0; i < r->coarse_path._length; ++i) {
    d += r->coarse_path._buffer[i].x + 2 * r->coarse_path._buffer[i].y;
  }
  for (uint32_t i = 0; i < r->states._length; ++i) {
    const terrain_msg_plan_RobotState* st = &r->states._buffer[i];
    for (int k = 0; k < 6; ++k) {
      d += st->body[k] + st->feet[k].x + 2 * st->feet[k].y + 3 * st->feet[k].z +
           (st->support[k] ? 1 : 0);
    }
  }
  for (uint32_t i = 0; i < r->transitions._length; ++i) {
    const terrain_msg_plan_Transition* t = &r->transitions._buffer[i];
    for (uint32_t j = 0; j < t->phases._length; ++j) {
      const terrain_msg_plan_TransitionPhase* ph = &t->phases._buffer[j];
      for (int k = 0; k < 6; ++k) {
        d += ph->body_start[k] + 2 * ph->body_end[k] + ph->feet_start[k].x + ph->feet_start[k].y +
             ph->feet_start[k].z + (ph->support[k] ? 1 : 0);
      }
      for (uint32_t w = 0; w < ph->swings._length; ++w) {
        const terrain_msg_plan_LegSwing* sw = &ph->swings._buffer[w];
        d += sw->leg;
        for (uint32_t q = 0; q < sw->points._length; ++q) {
          d += sw->points._buffer[q].x + sw->points._buffer[q].y + sw->points._buffer[q].z;
        }
      }
    }
  }
  d += r->statistics.length_m + r->statistics.rrt_iterations + r->statistics.replans;
  for (uint32_t i = 0; i < r->statistics.class_probability._length; ++i) {
    d += r->statistics.class_probability._buffer[i].class_id +
         r->statistics.class_probability._buffer[i].probability;
  }
  return d;
}

// --route SX,SY,GX,GY: a request a planner can answer quickly on a real map (start and goal
// [m], A* corridor only, configured class weights, answered once).
typedef struct Route {
  bool set;
  double start_x, start_y, goal_x, goal_y;
} Route;

static int WritePlans(dds_entity_t participant, const char** ids, int n_ids, int seconds,
                      bool xcdr2, const Route* route) {
  dds_entity_t topic = dds_create_topic(participant, &terrain_msg_plan_PlanRequest_desc,
                                        "terrain/plan_request", NULL, NULL);
  if (topic < 0) return Fail("plan_request topic", topic);
  dds_qos_t* qos = StateQos();
  if (xcdr2) {
    dds_data_representation_id_t xcdr2_only[1] = {DDS_DATA_REPRESENTATION_XCDR2};
    dds_qset_data_representation(qos, 1, xcdr2_only);
  }
  dds_entity_t writer = dds_create_writer(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  if (writer < 0) return Fail("plan_request writer", writer);
  // The answers (terrain-planner's, when one runs) and the services' heartbeats.
  dds_entity_t results =
      Reader(participant, &terrain_msg_plan_PlanResult_desc, "terrain/plan_result", StateQos());
  if (results < 0) return Fail("plan_result reader", results);
  dds_entity_t heartbeats =
      Reader(participant, &terrain_msg_system_Heartbeat_desc, "terrain/heartbeat", StatusQos());
  if (heartbeats < 0) return Fail("heartbeat reader", heartbeats);
  printf("READY\n");
  fflush(stdout);
  int tick = 0;
  dds_publication_matched_status_t st = {0};
  uint32_t incompatible = 0;
  for (; tick < seconds * 100; ++tick) {
    if (dds_get_publication_matched_status(writer, &st) == DDS_RETCODE_OK && st.current_count > 0)
      break;
    dds_offered_incompatible_qos_status_t iq;
    if (dds_get_offered_incompatible_qos_status(writer, &iq) == DDS_RETCODE_OK &&
        iq.total_count != incompatible) {
      incompatible = iq.total_count;
      printf("INCOMPATIBLE_QOS terrain/plan_request policy=%s count=%" PRIu32 "\n",
             iq.last_policy_id == DDS_DATA_REPRESENTATION_QOS_POLICY_ID ? "data_representation"
                                                                        : "other",
             iq.total_count);
      fflush(stdout);
    }
    if (StdinClosed(10)) return 0;
  }
  printf("MATCHED terrain/plan_request %" PRIu32 "\n", st.current_count);
  for (int i = 0; i < n_ids; ++i) {
    terrain_msg_plan_ClassWeight weights[2] = {{.class_id = 3, .weight = 2.5},
                                               {.class_id = 7, .weight = 0.25}};
    terrain_msg_plan_PlanRequest req;
    memset(&req, 0, sizeof req);
    req.header.stamp_ns = 1700000000123456789LL + i;
    req.header.frame_id = "map";
    req.header.sequence_number = (uint64_t)(41 + i);
    snprintf(req.request_id, sizeof req.request_id, "%s", ids[i]);
    req.start.x = 0.5;
    req.start.y = -1.25;
    req.start.yaw = 0.125;
    req.goal.x = 4.0 + i;
    req.goal.y = 2.75;
    req.goal.yaw = -1.5;
    req.class_weights._length = req.class_weights._maximum = 2;
    req.class_weights._buffer = weights;
    req.class_weights._release = false;
    req.options.geometric_only = false;
    req.options.full_plan = true;
    req.options.time_limit_s = 7.5;
    req.options.gait = terrain_msg_plan_GAIT_WAVE;
    req.options.replan = terrain_msg_plan_REPLAN_ON_PATH;
    if (route->set) {
      req.start.x = route->start_x;
      req.start.y = route->start_y;
      req.start.yaw = 0;
      req.goal.x = route->goal_x;
      req.goal.y = route->goal_y;
      req.goal.yaw = 0;
      req.class_weights._length = req.class_weights._maximum = 0;
      req.options.full_plan = true;
      req.options.gait = terrain_msg_plan_GAIT_AUTO;
      req.options.replan = terrain_msg_plan_REPLAN_NEVER;
    }
    dds_return_t rc = dds_write(writer, &req);
    if (rc != DDS_RETCODE_OK) return Fail("write plan request", rc);
    printf("WROTE %s\n", ids[i]);
  }
  fflush(stdout);
  for (; tick < seconds * 100; ++tick) {
    void* samples[1] = {NULL};
    dds_sample_info_t info;
    while (dds_take(results, samples, &info, 1, 1) > 0) {
      const terrain_msg_plan_PlanResult* r = samples[0];
      if (info.valid_data) {
        printf("plan_result request_id=%s status=%d revision=%" PRIu32
               " planner_instance_id=%" PRIu64 " replica_index=%u coarse_path=%" PRIu32
               " states=%" PRIu32 " transitions=%" PRIu32 " digest=%.9g message=%s\n",
               r->request_id, (int)r->status, r->revision, r->planner_instance_id,
               (unsigned)r->replica_index, r->coarse_path._length, r->states._length,
               r->transitions._length, PlanDigest(r), r->message);
      }
      dds_return_loan(results, samples, 1);
      samples[0] = NULL;
    }
    while (dds_take(heartbeats, samples, &info, 1, 1) > 0) {
      const terrain_msg_system_Heartbeat* h = samples[0];
      if (info.valid_data) {
        printf("service_heartbeat service=%s instance_id=%" PRIu64 " state=%d\n", h->service,
               h->instance_id, (int)h->state);
      }
      dds_return_loan(heartbeats, samples, 1);
      samples[0] = NULL;
    }
    fflush(stdout);
    if (StdinClosed(10)) break;
  }
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr,
            "usage: %s read|write-plan --domain N [--id ID ...] [--seconds S] [--xcdr2] "
            "[--route SX,SY,GX,GY]\n",
            argv[0]);
    return 2;
  }
  const char* mode = argv[1];
  int domain = 0;
  int seconds = 50;
  const char* ids[16];
  int n_ids = 0;
  bool xcdr2 = false;
  Route route = {.set = false};
  for (int i = 2; i < argc; i += 2) {
    if (strcmp(argv[i], "--xcdr2") == 0) {
      xcdr2 = true;
      --i;
    } else if (i + 1 >= argc) {
      fprintf(stderr, "option %s needs a value\n", argv[i]);
      return 2;
    } else if (strcmp(argv[i], "--domain") == 0) {
      domain = atoi(argv[i + 1]);
    } else if (strcmp(argv[i], "--seconds") == 0) {
      seconds = atoi(argv[i + 1]);
    } else if (strcmp(argv[i], "--route") == 0) {
      route.set = sscanf(argv[i + 1], "%lf,%lf,%lf,%lf", &route.start_x, &route.start_y,
                         &route.goal_x, &route.goal_y) == 4;
      if (!route.set) {
        fprintf(stderr, "--route needs SX,SY,GX,GY, got %s\n", argv[i + 1]);
        return 2;
      }
    } else if (strcmp(argv[i], "--id") == 0 && n_ids < 16) {
      ids[n_ids++] = argv[i + 1];
    } else {
      fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  dds_entity_t participant = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (participant < 0) return Fail("participant", participant);
  int rc;
  if (strcmp(mode, "read") == 0) {
    rc = Read(participant, seconds);
  } else if (strcmp(mode, "write-plan") == 0 && n_ids > 0) {
    rc = WritePlans(participant, ids, n_ids, seconds, xcdr2, &route);
  } else {
    fprintf(stderr, "unknown mode %s (or write-plan without --id)\n", mode);
    rc = 2;
  }
  dds_delete(participant);
  return rc;
}
