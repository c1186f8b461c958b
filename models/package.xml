<?xml version="1.0"?>
<!-- Lets Drake's PackageMap resolve package://tabletennis_models/... to this folder. -->
<package format="2">
  <name>tabletennis_models</name>
  <version>0.1.0</version>
  <description>
    Models for the tabletennis framework: the 7-DoF Barrett WAM hanging from the ceiling, a 16 cm
    table-tennis racket, an ITTF table with net, the floor and a 40 mm ball. Authored from the facts
    in models/README.md.
  </description>
  <maintainer email="tabletennis@example.invalid">tabletennis developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
