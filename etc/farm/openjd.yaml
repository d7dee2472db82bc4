# litblit as an Open Job Description job (specification 2023-09, with the
# TASK_CHUNKING extension): one step whose tasks each render a contiguous
# chunk of frames. Runs on any OpenJD scheduler (AWS Deadline Cloud, ...)
# and locally with the openjd CLI:
#
#   openjd run etc/farm/openjd.yaml --step Render \
#       -p JobFile=/shared/shot/job.json -p OutDir=/shared/shot/out \
#       -p Frames=0-99 -p ChunkSize=10
#
# What to set (job parameters below): JobFile and OutDir (on storage every
# worker sees), Frames (0-based, "0-(frames-1)" for the whole job), ChunkSize
# (frames per task) and Litblit (the binary on the workers). Each task gets
# Task.Param.Frame as a range expression "A-B" (or "A" for a one-frame
# chunk); litblit's --range takes both forms. --progress openjd prints the
# openjd_progress / openjd_status lines the worker shows as task progress;
# a failing task exits non-zero, and a retried one skips frames already
# present and valid in OutDir. OutDir/litblit.json records the job its
# frames belong to: a task of another job on OutDir exits 2.
specificationVersion: jobtemplate-2023-09
extensions:
  - TASK_CHUNKING
name: litblit render
parameterDefinitions:
  - name: JobFile
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The litblit job file (JSON).
  - name: OutDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: The output folder for the frames.
  - name: Frames
    type: STRING
    default: "0-31"
    description: Frames to render, 0-based, as A-B.
  - name: ChunkSize
    type: INT
    default: 10
    minValue: 1
    description: Frames per task.
  - name: Litblit
    type: STRING
    default: litblit
    description: The litblit command on the workers.
steps:
  - name: Render
    parameterSpace:
      taskParameterDefinitions:
        - name: Frame
          type: CHUNK[INT]
          range: "{{Param.Frames}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: CONTIGUOUS
    script:
      actions:
        onRun:
          command: "{{Task.File.Render}}"
      embeddedFiles:
        - name: Render
          type: TEXT
          runnable: true
          data: |
            #!/bin/sh
            # this task's chunk: {{Task.Param.Frame}} ("A-B" or "A")
            exec "{{Param.Litblit}}" render "{{Param.JobFile}}" \
                --range "{{Task.Param.Frame}}" -o "{{Param.OutDir}}" \
                --progress openjd
