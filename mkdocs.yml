# `make docs` builds docs/ into site/ (mkdocs-material); --strict turns every broken link or
# anchor into an error (test/test_docs.py runs it).
site_name: uav_fuzzy_nav
site_description: Cascaded fuzzy reactive navigation for small UAVs on ROS 2 Jazzy
docs_dir: docs
site_dir: site
theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Architecture: architecture.md
  - ROS interface: ros-interface.md
  - Algorithm: algorithm.md
  - Results: results.md
  - Several UAVs: multi-uav.md
  - Traffic from a receiver: traffic.md
  - ArduPilot (ROS 2 / DDS): ardupilot.md
  - MAVLink (PX4 / ArduPilot): mavlink.md
  - Safety evaluation: evaluation.md
  - Fault campaign: fault-campaign.md
  - Performance: performance.md
  - Testing: testing.md
  - Command-line tools: tools.md
  - Known limitations: limitations.md
