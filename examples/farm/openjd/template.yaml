# Open Job Description job template (the job format that AWS Deadline Cloud runs): one
# look over a frame range, one task per chunk of ChunkSize frames, then a check that the
# sequence is complete. Check it with `openjd check`, run it on this machine with
# `openjd run` (examples/farm/README.md), submit it to Deadline Cloud as a job bundle.
specificationVersion: jobtemplate-2023-09
name: "cosmetic {{Param.FrameStart}}-{{Param.FrameEnd}}"
description: >
  cosmetic batch over a frame range: a task per chunk (cosmetic batch --chunk i/n over
  the whole range, n = ceil(frames / ChunkSize), so landmark smoothing sees the whole
  shot), then cosmetic batch --verify over the range.
parameterDefinitions:
  - name: Cosmetic
    type: STRING
    description: The cosmetic binary on the workers (a name on PATH or an absolute path).
    default: cosmetic
    minLength: 1
  - name: Style
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The look, a .style.exr written by `cosmetic style extract`.
  - name: Plates
    type: PATH
    dataFlow: IN
    description: The target frames, a pattern with #### or %04d (e.g. /shots/sh010/plates/b.####.exr).
  - name: Landmarks
    type: PATH
    dataFlow: IN
    description: Landmarks of each frame, a pattern (or one file for every frame).
  - name: Output
    type: PATH
    dataFlow: OUT
    description: The graded frames, a pattern with #### or %04d; its folder must exist.
  - name: FrameStart
    type: INT
    description: First frame.
    default: 1001
  - name: FrameEnd
    type: INT
    description: Last frame.
    default: 1100
  - name: ChunkSize
    type: INT
    description: Frames per task at most (each task renders ChunkSize or ChunkSize - 1 frames, or fewer in a short range).
    default: 10
    minValue: 1
  - name: Threads
    type: INT
    description: Frames at once in a task (cosmetic batch --jobs).
    default: 1
    minValue: 1
steps:
  - name: Render
    parameterSpace:
      taskParameterDefinitions:
        - name: ChunkStart
          type: INT
          # One task per ChunkSize frames: its value is the first frame of a fixed-size
          # chunk, and the task renders chunk i of n (balanced) of the whole range.
          range: "{{Param.FrameStart}}-{{Param.FrameEnd}}:{{Param.ChunkSize}}"
    hostRequirements:
      amounts:
        - name: amount.worker.vcpu
          min: 1
        # MiB a worker needs for one task: about 200 + Threads x 800 for 2K plates
        # (examples/farm/README.md "Memory"); a literal, since a parameter here needs
        # the FEATURE_BUNDLE_1 extension.
        - name: amount.worker.memory
          min: 1000
    script:
      actions:
        onRun:
          command: bash
          args:
            - "{{Task.File.Render}}"
            - "{{Param.Cosmetic}}"
            - "{{Param.Style}}"
            - "{{Param.Plates}}"
            - "{{Param.Landmarks}}"
            - "{{Param.Output}}"
            - "{{Param.FrameStart}}"
            - "{{Param.FrameEnd}}"
            - "{{Param.ChunkSize}}"
            - "{{Task.Param.ChunkStart}}"
            - "{{Param.Threads}}"
          cancelation:
            mode: NOTIFY_THEN_TERMINATE
      embeddedFiles:
        - name: Render
          type: TEXT
          data: |
            set -euo pipefail
            cosmetic=$1 style=$2 plates=$3 landmarks=$4 output=$5
            first=$6 last=$7 size=$8 start=$9 threads=${10}
            n=$(( (last - first) / size + 1 ))
            i=$(( (start - first) / size + 1 ))
            echo "cosmetic: chunk $i/$n of frames $first-$last"
            # --skip-existing: a retried task keeps the frames its first try wrote.
            exec "$cosmetic" batch --style "$style" --target "$plates" \
              --target-landmarks "$landmarks" -o "$output" \
              --frames "$first-$last" --chunk "$i/$n" --jobs "$threads" --skip-existing
  - name: Verify
    dependencies:
      - dependsOn: Render
    script:
      actions:
        onRun:
          command: "{{Param.Cosmetic}}"
          args:
            - batch
            - --verify
            - --style
            - "{{Param.Style}}"
            - --target
            - "{{Param.Plates}}"
            - --target-landmarks
            - "{{Param.Landmarks}}"
            - -o
            - "{{Param.Output}}"
            - --frames
            - "{{Param.FrameStart}}-{{Param.FrameEnd}}"
