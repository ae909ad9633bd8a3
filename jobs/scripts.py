"""Lua scripts that change a job's state atomically (one script = one Redis transaction)."""

from __future__ import annotations

NOW = """
local function now()
  local t = redis.call('TIME')
  return tonumber(t[1]) + tonumber(t[2]) / 1e6
end
"""

# KEYS: job, task, running, lease.  ARGV: task id, lease token, lease ms, RQ job id.
# The running hash expires with the job (a cancelled job's dead tasks leave no key for ever).
# Returns the job status after the claim, 'gone' (no such task, or done) or 'busy' (leased).
# The task keeps the id of the RQ job that claimed it (``rq_job``), so that RQ's leftover entry
# of that job, if its worker dies mid-run, is left to the lease reaper (JobStore.rescue).
CLAIM = NOW + """
local state = redis.call('HGET', KEYS[2], 'state')
if (not state) or state == 'done' then return 'gone' end
if redis.call('EXISTS', KEYS[4]) == 1 then return 'busy' end
redis.call('SET', KEYS[4], ARGV[2], 'PX', ARGV[3])
redis.call('HSET', KEYS[2], 'state', 'running', 'rq_job', ARGV[4])
redis.call('HINCRBY', KEYS[2], 'runs', 1)
redis.call('HSET', KEYS[3], ARGV[1], 'solving')
redis.call('EXPIREAT', KEYS[3], redis.call('HGET', KEYS[1], 'expire_at'))
local status = redis.call('HGET', KEYS[1], 'status')
if status == 'queued' then
  status = 'running'
  redis.call('HSET', KEYS[1], 'status', status, 'started_at', now())
end
return status
"""

# KEYS: running, lease.  ARGV: task id, lease token, lease ms, phase.
# Extends the lease and records the phase; 0 when the lease was lost.
HEARTBEAT = """
if redis.call('GET', KEYS[2]) ~= ARGV[2] then return 0 end
redis.call('PEXPIRE', KEYS[2], ARGV[3])
redis.call('HSET', KEYS[1], ARGV[1], ARGV[4])
return 1
"""

# KEYS: task, running, lease.  ARGV: task id, lease token.
# Gives a task back to the queue after its run raised (RQ's retry then runs the same RQ job
# again, so the task forgets which RQ job claimed it).
RELEASE = """
if redis.call('GET', KEYS[3]) ~= ARGV[2] then return 0 end
redis.call('DEL', KEYS[3])
redis.call('HDEL', KEYS[2], ARGV[1])
redis.call('HDEL', KEYS[1], 'rq_job')
if redis.call('HGET', KEYS[1], 'state') == 'running' then
  redis.call('HSET', KEYS[1], 'state', 'queued')
end
return 1
"""

# KEYS: job, task, running, lease, boxes, order, result order, tally, trace, then the
#       c.indexes index keys, then one task key per child.
# ARGV: task id, lease token, JSON {index: [[box keys] per index key], ranked: [result order
#       members], tally: {summary counter: boxes}, children: [[field, value, ...] per child],
#       truncate: 1 to truncate the job, found, classified, processed, trace: the run's trace
#       entry (JSON text)}, then box key, record, box key, record, ...
# Records a task's boxes, its trace entry, and registers its children (JobStore.commit chose
# them), once, and only while the token holds the task's lease: a repeated commit, or a stale
# worker's after a re-run, is a no-op.  The done task drops its boxes.  The pending-task
# counter moves in the same script, so the job reaches its final status exactly once.  Every
# key is a KEYS entry of the one job (jobs.keys: one hash slot).
# Returns {1, children registered, tasks pending} or {0, 0, 0} for a refused commit.
COMMIT = NOW + """
local BATCH = 512
local function zadd_all(key, members)
  for i = 1, #members, BATCH do
    local args = {}
    for j = i, math.min(i + BATCH - 1, #members) do
      args[#args + 1] = 0
      args[#args + 1] = members[j]
    end
    redis.call('ZADD', key, unpack(args))
  end
end
local job, task, running, lease = KEYS[1], KEYS[2], KEYS[3], KEYS[4]
local boxes, order, ranked, tally, trace = KEYS[5], KEYS[6], KEYS[7], KEYS[8], KEYS[9]
local state = redis.call('HGET', task, 'state')
if (not state) or state == 'done' or redis.call('GET', lease) ~= ARGV[2] then return {0, 0, 0} end
local c = cjson.decode(ARGV[3])
local expire_at = redis.call('HGET', job, 'expire_at')
local status = redis.call('HGET', job, 'status')
redis.call('HSET', task, 'state', 'done')
redis.call('HDEL', task, 'boxes', 'solutions')
redis.call('HDEL', running, ARGV[1])
redis.call('DEL', lease)
redis.call('HSET', trace, ARGV[1], c.trace)
local added = 0
if status == 'running' then
  local box_keys = {}
  for i = 4, #ARGV, 2 * BATCH do
    redis.call('HSET', boxes, unpack(ARGV, i, math.min(i + 2 * BATCH - 1, #ARGV)))
  end
  for i = 4, #ARGV, 2 do box_keys[#box_keys + 1] = ARGV[i] end
  zadd_all(order, box_keys)
  zadd_all(ranked, c.ranked)
  for i, members in ipairs(c.index) do
    zadd_all(KEYS[9 + i], members)
    redis.call('EXPIREAT', KEYS[9 + i], expire_at)
  end
  for counter, n in pairs(c.tally) do redis.call('HINCRBY', tally, counter, n) end
  redis.call('HINCRBY', job, 'boxes_found', c.found)
  redis.call('HINCRBY', job, 'boxes_classified', c.classified)
  redis.call('HINCRBY', job, 'boxes_processed', c.processed)
  if c.truncate == 1 then redis.call('HSET', job, 'truncated', '1') end
  for i, fields in ipairs(c.children) do
    local key = KEYS[9 + #c.index + i]
    redis.call('HSET', key, unpack(fields))
    redis.call('EXPIREAT', key, expire_at)
    added = added + 1
  end
  redis.call('HINCRBY', job, 'tasks_total', added)
end
redis.call('HINCRBY', job, 'tasks_done', 1)
local pending = redis.call('HINCRBY', job, 'pending', added - 1)
if pending <= 0 and status == 'running' then
  local final = 'done'
  if redis.call('HGET', job, 'truncated') == '1' then final = 'truncated' end
  redis.call('HSET', job, 'status', final, 'finished_at', now())
end
for _, key in ipairs({boxes, order, ranked, tally, trace}) do
  if redis.call('EXISTS', key) == 1 then redis.call('EXPIREAT', key, expire_at) end
end
return {1, added, pending}
"""

# KEYS: job.  ARGV: new status (cancelled or failed), error message.
# Ends a queued or running job (its remaining tasks then finish without work); returns the
# status it has afterwards.
END = NOW + """
local status = redis.call('HGET', KEYS[1], 'status')
if status ~= 'queued' and status ~= 'running' then return status end
redis.call('HSET', KEYS[1], 'status', ARGV[1], 'finished_at', now(), 'error', ARGV[2])
return ARGV[1]
"""
