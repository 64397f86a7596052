"""Instruction manuals: line-art diagrams, camera choice, part names, step texts, pages.

    render.LineArtRenderer      headless line art + segmentation (moderngl, EGL)
    render.difference_image     |I_prev - I_cur|, step 0 against a blank page
    cameras                     the isometric cameras and their orthographic framing
    camera_choice.rank_cameras  the appendix's visibility score
    names.name_parts            similar-part groups and their unique generic names
    step_geometry, text         what a step does, in varied manual sentences
    writers                     template writer (default) or a chat-completions VLM
    build.build_manuals         the stage: a dataset folder -> a manuals folder
    bench.bench_render          diagrams per second
"""
